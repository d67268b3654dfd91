#pragma once
// A tiny dataset in the reference layout, written to a temporary folder, for the data tests.
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <unistd.h>
#include <vector>

#include "engine/rng.h"
#include "train/data/dataset.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"

namespace mondi::data::testing {

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

inline std::filesystem::path temp_folder(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("mondi_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// temp_folder(name) for the life of the test program: removed when it exits, unless MONDI_KEEP_TEST_FILES
// is set (to look at the outputs). Hold one as a function-local static.
struct ScratchFolder {
  std::filesystem::path path;
  explicit ScratchFolder(const std::string& name) : path(temp_folder(name)) {}
  ~ScratchFolder() {
    std::error_code ec;
    if (!std::getenv("MONDI_KEEP_TEST_FILES")) std::filesystem::remove_all(path, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
};

// Deterministic image with integral values 0..255.
inline Tensor test_image(int64_t H, int64_t W, uint64_t seed) {
  Tensor t = Tensor::empty({H, W, 3});
  Rng r(seed, stream_id("test_image"));
  for (int64_t i = 0; i < t.numel(); ++i) t.data<float>()[i] = float(r.below(uint64_t(i), 256));
  return t;
}

// Depth with a fraction `density` of non-zero pixels, values multiples of 1/256 in (0, 10).
inline Tensor test_depth(int64_t H, int64_t W, uint64_t seed, double density) {
  Tensor t = Tensor::zeros({H, W});
  Rng r(seed, stream_id("test_depth"));
  for (int64_t i = 0; i < t.numel(); ++i)
    if (r.uniform(uint64_t(i)) < density) t.data<float>()[i] = float(1 + r.below(uint64_t(i), 2559)) / 256.0f;
  return t;
}

struct TinySet {
  std::filesystem::path dir;
  StreamLists left, right;
  int64_t n = 0, H = 0, W = 0;
  int M = 0;
};

// Writes n samples (triplets H×W) with sparse depth, ground truth, validity, M teachers, K.npy,
// K.txt-based lists for the right stream, focal-baseline and pose files; `stereo` adds a right stream.
inline TinySet make_tiny_set(const std::string& name, int64_t n, int64_t H, int64_t W, int M, bool stereo) {
  namespace fs = std::filesystem;
  TinySet s;
  s.dir = temp_folder(name);
  s.n = n, s.H = H, s.W = W, s.M = M;
  for (int cam = 0; cam < (stereo ? 2 : 1); ++cam) {
    StreamLists& L = cam == 0 ? s.left : s.right;
    std::string c = "cam" + std::to_string(cam);
    fs::create_directories(s.dir / c);
    std::vector<std::string> img, sz, gt, val, K, fb, pose;
    std::vector<std::vector<std::string>> teach(static_cast<std::size_t>(M));
    for (int64_t i = 0; i < n; ++i) {
      uint64_t seed = uint64_t(100 * cam + i);
      std::string b = c + "/" + std::to_string(i);
      write_image_triplet((s.dir / (b + "_image.png")).string(), test_image(H, W, seed * 3), test_image(H, W, seed * 3 + 1),
                          test_image(H, W, seed * 3 + 2));
      Tensor z = test_depth(H, W, seed, 0.2);
      write_depth((s.dir / (b + "_sparse.png")).string(), z);
      write_validity((s.dir / (b + "_valid.png")).string(), validity_from_depth(z));
      write_depth((s.dir / (b + "_gt.png")).string(), test_depth(H, W, seed + 1000, 0.7));
      for (int m = 0; m < M; ++m) {
        std::string t = b + "_teacher" + std::to_string(m) + ".png";
        write_depth((s.dir / t).string(), test_depth(H, W, seed + 2000 + uint64_t(m), 1.0));
        teach[std::size_t(m)].push_back(t);
      }
      Mat3 k = {100.0 + double(i), 0, W / 2.0 + 0.25, 0, 101.0 + double(i), H / 2.0 - 0.5, 0, 0, 1};
      if (cam == 0) write_intrinsics_npy((s.dir / (b + "_K.npy")).string(), k);
      else write_intrinsics_txt((s.dir / (b + "_K.txt")).string(), k);
      write_focal_baseline((s.dir / (b + "_fb.npy")).string(), {100.0 + double(i), 0.5});
      RelativePoses p{mat4_identity(), mat4_identity()};
      p.to_prev[3] = 0.01 * double(i + 1), p.to_next[11] = -0.02 * double(i + 1);
      write_pose_file((s.dir / (b + "_pose.txt")).string(), p);
      img.push_back(b + "_image.png"), sz.push_back(b + "_sparse.png"), gt.push_back(b + "_gt.png");
      val.push_back(b + "_valid.png"), K.push_back(b + (cam == 0 ? "_K.npy" : "_K.txt"));
      fb.push_back(b + "_fb.npy"), pose.push_back(b + "_pose.txt");
    }
    auto list = [&](const std::string& what, const std::vector<std::string>& v) {
      std::string f = (s.dir / (c + "_" + what + ".txt")).string();
      write_path_list(f, v);
      return f;
    };
    L.image = list("image", img), L.sparse_depth = list("sparse_depth", sz), L.ground_truth = list("ground_truth", gt);
    L.validity_map = list("validity_map", val), L.intrinsics = list("intrinsics", K);
    L.focal_length_baseline = list("focal_length_baseline", fb), L.pose = list("pose", pose);
    for (int m = 0; m < M; ++m) L.teachers.push_back(list("teacher" + std::to_string(m), teach[std::size_t(m)]));
  }
  return s;
}

inline DatasetConfig tiny_config(const TinySet& s, bool stereo) {
  DatasetConfig c;
  c.stream0 = s.left;
  if (stereo) c.stream1 = s.right;
  c.root = s.dir.string();
  return c;
}

}  // namespace mondi::data::testing
