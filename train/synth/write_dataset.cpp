#include "train/synth/write_dataset.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "engine/colormap.h"
#include "engine/npy.h"
#include "engine/file_writer.h"
#include "engine/png.h"
#include "train/synth/sequence.h"

namespace fs = std::filesystem;

namespace mondi::synth {
namespace {

int split_size(const SynthOptions& o, Split s) {
  return s == Split::Train ? o.n_train : (s == Split::Val ? o.n_val : o.n_test);
}

Sequence sequence_for(const SynthOptions& o, Split split, int seq) {
  uint64_t sub = uint64_t(split) * 1000003ull + uint64_t(seq);
  if (o.mode == SynthMode::Void) return make_room(Rng(o.seed, stream_id("synth-room", sub)), o.samples_per_sequence);
  return make_street(Rng(o.seed, stream_id("synth-street", sub)), o.samples_per_sequence);
}

Rng sample_rng(const SynthOptions& o, Split split, int index, const char* purpose) {
  return Rng(o.seed, stream_id(purpose, uint64_t(split) * 1000003ull + uint64_t(index)));
}

std::string padded(int v, int digits) {
  std::string s = std::to_string(v);
  return std::string(s.size() < size_t(digits) ? digits - s.size() : 0, '0') + s;
}

RenderOptions render_options(const SynthOptions& o) {
  RenderOptions r;
  r.antialias = o.antialias;
  if (o.mode == SynthMode::Kitti) r.max_depth = o.lidar.max_depth;
  return r;
}

Image8 triplet_image(const Frame* f, int n) {
  Image8 im;
  im.H = f[0].height;
  im.W = f[0].width * n;
  im.C = 3;
  im.px.resize(size_t(im.H) * im.W * 3);
  for (int k = 0; k < n; ++k)
    for (int y = 0; y < im.H; ++y)
      std::copy_n(f[k].rgb.begin() + size_t(y) * f[k].width * 3, size_t(f[k].width) * 3,
                  im.px.begin() + (size_t(y) * im.W + size_t(k) * f[k].width) * 3);
  return im;
}

Tensor depth_tensor(const std::vector<float>& z, int H, int W) { return Tensor::from({H, W}, z); }

Image16 validity_image(const std::vector<float>& z, int H, int W) {
  Image16 im;
  im.H = H;
  im.W = W;
  im.px.resize(z.size());
  for (size_t i = 0; i < z.size(); ++i) im.px[i] = z[i] > 0 ? 256 : 0;
  return im;
}

Tensor k_tensor(const Intrinsics& K) {
  return Tensor::from({3, 3}, std::vector<double>{K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1});
}

void write_text(const fs::path& path, const std::string& text) { write_file_atomic(path.string(), text); }

std::string matrix_text(const Rigid& T) {
  char buf[128];
  std::string s;
  for (int i = 0; i < 3; ++i) {
    std::snprintf(buf, sizeof buf, "%.10g %.10g %.10g %.10g\n", T.R.m[i][0], T.R.m[i][1], T.R.m[i][2], T.t[i]);
    s += buf;
  }
  return s + "0 0 0 1\n";
}

std::string k_text(const Intrinsics& K) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.10g 0 %.10g\n0 %.10g %.10g\n0 0 1\n", K.fx, K.cx, K.fy, K.cy);
  return buf;
}

fs::path ensure_parent(const fs::path& p) {
  fs::create_directories(p.parent_path());
  return p;
}

// Index-aligned list files, filled per sample (any order) and written at the end; entries relative to
// the dataset root, as the reference's lists are relative to its repository root.
class Lists {
 public:
  explicit Lists(fs::path root) : root_(std::move(root)) {}
  void set(const fs::path& list, int n, int i, const fs::path& entry) {
    std::lock_guard<std::mutex> lock(mu_);
    auto& v = lists_[list];
    v.resize(size_t(n));
    v[size_t(i)] = entry.lexically_relative(root_).generic_string();
  }
  void write() const {
    for (const auto& [path, entries] : lists_) {
      std::string text;
      for (const auto& e : entries) text += e + "\n";
      write_text(ensure_parent(path), text);
    }
  }

 private:
  fs::path root_;
  std::mutex mu_;
  std::map<fs::path, std::vector<std::string>> lists_;
};

// [image t | colour-mapped depth (near = red) | sparse points over the darkened image], side by side
// (VOID) or stacked (KITTI).
void write_preview(const fs::path& path, const Frame& f, const std::vector<float>& sparse, double max_depth, bool stacked) {
  const int H = f.height, W = f.width;
  Tensor depth = depth_tensor(f.depth, H, W), sp = depth_tensor(sparse, H, W);
  Image8 dz = colorize(depth, 0.0, max_depth, &depth, true), sz = colorize(sp, 0.0, max_depth, &sp, true);
  Image8 out;
  out.C = 3;
  out.W = stacked ? W : 3 * W;
  out.H = stacked ? 3 * H : H;
  out.px.assign(size_t(out.W) * out.H * 3, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      size_t i = size_t(y) * W + x;
      for (int panel = 0; panel < 3; ++panel) {
        int ox = stacked ? x : x + panel * W, oy = stacked ? y + panel * H : y;
        uint8_t* o = &out.px[(size_t(oy) * out.W + ox) * 3];
        for (int c = 0; c < 3; ++c) {
          if (panel == 0) o[c] = f.rgb[3 * i + c];
          else if (panel == 1) o[c] = dz.px[3 * i + c];
          else o[c] = sparse[i] > 0 ? sz.px[3 * i + c] : uint8_t(f.rgb[3 * i + c] / 3);
        }
      }
    }
  write_png8(ensure_parent(path).string(), out);
}

void write_void_sample(const SynthOptions& o, Split split, int i, int n, const fs::path& root, Lists& lists) {
  VoidSample s = make_void_sample(o, split, i);
  const bool train = split == Split::Train;
  const int H = o.height, W = o.width;
  fs::path seq_dir = root / "data/void_synth/data" / s.sequence;
  fs::path image = seq_dir / "image" / (s.frame + ".png");
  fs::path gt = seq_dir / "ground_truth" / (s.frame + ".png");
  fs::path k_npy = seq_dir / "K.npy";
  write_png8(ensure_parent(image).string(), train ? triplet_image(s.frames, 3) : triplet_image(&s.frames[1], 1));
  write_depth_png(ensure_parent(gt).string(), depth_tensor(s.frames[1].depth, H, W));
  fs::path pose = seq_dir / "pose" / (s.frame + ".txt");
  if (train) write_text(ensure_parent(pose), matrix_text(s.to_prev) + matrix_text(s.to_next));
  if (i < o.preview)
    write_preview(root / "preview" / (std::string(split_name(split)) + "_" + padded(i, 4) + ".png"), s.frames[1],
                  s.sparse.back(), 8.0, false);
  const std::string sp = split == Split::Train ? "train" : (split == Split::Val ? "val" : "test");
  const fs::path list_dir = root / (train ? "training" : (split == Split::Val ? "validation" : "testing")) / "void";
  for (size_t d = 0; d < o.n_points.size(); ++d) {
    const std::string ds = std::to_string(o.n_points[d]);
    fs::path dens_dir = root / "data/void_synth" / ("void_" + ds) / "data" / s.sequence;
    fs::path sparse = dens_dir / "sparse_depth" / (s.frame + ".png");
    fs::path valid = dens_dir / "validity_map" / (s.frame + ".png");
    write_depth_png(ensure_parent(sparse).string(), depth_tensor(s.sparse[d], H, W));
    write_png16(ensure_parent(valid).string(), validity_image(s.sparse[d], H, W));
    auto list = [&](const char* what) { return list_dir / ("void_" + sp + "_" + what + "_" + ds + ".txt"); };
    lists.set(list("image"), n, i, image);
    lists.set(list("sparse_depth"), n, i, sparse);
    lists.set(list("validity_map"), n, i, valid);
    lists.set(list("ground_truth"), n, i, gt);
    lists.set(list("intrinsics"), n, i, k_npy);
    if (train) lists.set(list("pose"), n, i, pose);
  }
}

void write_kitti_sample(const SynthOptions& o, Split split, int i, int n, const fs::path& root, Lists& lists) {
  KittiSample s = make_kitti_sample(o, split, i);
  const bool train = split == Split::Train;
  const int H = o.height, W = o.width;
  fs::path drive_dir = root / "data/kitti_synth" / split_name(split) / s.drive;
  struct Cam {
    const char* side;
    const char* image_dir;
    const Frame* frames;
    const std::vector<float>* sparse;
    const Rigid *to_prev, *to_next;
  };
  std::vector<Cam> cams = {{"left", "image_02", s.left, &s.sparse_left, &s.left_to_prev, &s.left_to_next}};
  if (train) cams.push_back({"right", "image_03", s.right, &s.sparse_right, &s.right_to_prev, &s.right_to_next});
  if (i < o.preview)
    write_preview(root / "preview" / (std::string(split_name(split)) + "_" + padded(i, 4) + ".png"), s.left[1],
                  s.sparse_left, o.lidar.max_depth, true);
  for (const Cam& c : cams) {
    fs::path image = drive_dir / c.image_dir / (s.frame + ".png");
    fs::path sparse = drive_dir / "proj_depth/velodyne_raw" / c.image_dir / (s.frame + ".png");
    fs::path gt = drive_dir / "proj_depth/groundtruth" / c.image_dir / (s.frame + ".png");
    fs::path pose = drive_dir / "pose" / c.image_dir / (s.frame + ".txt");
    fs::path k_npy = drive_dir / (std::string("intrinsics_") + c.side + ".npy");
    fs::path fb_npy = drive_dir / (std::string("focal_length_baseline_") + c.side + ".npy");
    write_png8(ensure_parent(image).string(), train ? triplet_image(c.frames, 3) : triplet_image(&c.frames[1], 1));
    write_depth_png(ensure_parent(sparse).string(), depth_tensor(*c.sparse, H, W));
    write_depth_png(ensure_parent(gt).string(), depth_tensor(c.frames[1].depth, H, W));
    if (train) {
      write_text(ensure_parent(pose), matrix_text(*c.to_prev) + matrix_text(*c.to_next));
      for (const char* prefix : {"kitti_train_", "kitti_train_nonstatic_"}) {
        auto list = [&](const char* what) {
          return root / "training/kitti" / (std::string(prefix) + what + "_" + c.side + ".txt");
        };
        lists.set(list("images"), n, i, image);
        lists.set(list("sparse_depth"), n, i, sparse);
        lists.set(list("ground_truth"), n, i, gt);
        lists.set(list("intrinsics"), n, i, k_npy);
        lists.set(list("focal_length_baseline"), n, i, fb_npy);
        lists.set(list("pose"), n, i, pose);
      }
    } else {
      const std::string sp = split == Split::Val ? "val" : "test";
      auto list = [&](const char* what) {
        return root / (split == Split::Val ? "validation/kitti" : "testing/kitti") / ("kitti_" + sp + "_" + what + ".txt");
      };
      lists.set(list("image"), n, i, image);
      lists.set(list("sparse_depth"), n, i, sparse);
      lists.set(list("ground_truth"), n, i, gt);
      lists.set(list("intrinsics"), n, i, k_npy);
    }
  }
}

// Per-sequence files (intrinsics, focal length · baseline), written once after the samples.
void write_sequence_files(const SynthOptions& o, Split split, int seq, const fs::path& root) {
  Intrinsics K = synth_intrinsics(o.mode, o.height, o.width);
  if (o.mode == SynthMode::Void) {
    fs::path dir = root / "data/void_synth/data" / (std::string(split_name(split)) + "_room_" + padded(seq, 4));
    save_npy(ensure_parent(dir / "K.npy").string(), k_tensor(K));
    write_text(dir / "K.txt", k_text(K));
    return;
  }
  fs::path dir = root / "data/kitti_synth" / split_name(split) / (std::string("synth_") + split_name(split) + "_drive_" +
                                                                 padded(seq, 4) + "_sync");
  for (const char* side : {"left", "right"}) {
    if (split != Split::Train && std::string(side) == "right") continue;
    save_npy(ensure_parent(dir / (std::string("intrinsics_") + side + ".npy")).string(), k_tensor(K));
    if (split == Split::Train)
      save_npy((dir / (std::string("focal_length_baseline_") + side + ".npy")).string(),
               Tensor::from({2}, std::vector<double>{K.fx, o.baseline}));
  }
}

std::string options_text(const SynthOptions& o, const fs::path& root) {
  std::ostringstream s;
  s << "mondi synth\nroot " << root.string() << "\nmode " << (o.mode == SynthMode::Void ? "void" : "kitti")
    << "\nseed " << o.seed << "\nn_train " << o.n_train << "\nn_val " << o.n_val << "\nn_test " << o.n_test
    << "\nheight " << o.height << "\nwidth " << o.width << "\n";
  if (o.mode == SynthMode::Void) {
    s << "n_points";
    for (int p : o.n_points) s << " " << p;
    s << "\nsparse_noise " << o.sparse_noise << "\n";
  } else {
    s << "baseline " << o.baseline << "\nlidar_lines " << o.lidar.lines << "\nlidar_density " << o.lidar.density
      << "\nmax_depth " << o.lidar.max_depth << "\n";
  }
  s << "preview " << o.preview << "\nsamples_per_sequence " << o.samples_per_sequence << "\nantialias " << (o.antialias ? 1 : 0)
    << "\nlist paths: relative to the root\n";
  return s.str();
}

}  // namespace

const char* split_name(Split s) { return s == Split::Train ? "train" : (s == Split::Val ? "val" : "test"); }

Intrinsics synth_intrinsics(SynthMode mode, int height, int width) {
  Intrinsics K;
  if (mode == SynthMode::Void) {  // VOID: fx ≈ 0.8 W (640×480, fx ≈ 514)
    K.fx = K.fy = 0.8 * width;
    K.cx = 0.5 * width;
    K.cy = 0.5 * height;
  } else {  // KITTI: f ≈ 721.5 at W = 1242, horizon a little above the image centre
    K.fx = K.fy = 721.5377 / 1242.0 * width;
    K.cx = 0.5 * width;
    K.cy = 0.47 * height;
  }
  return K;
}

SynthOptions resolve(const SynthOptions& in) {
  SynthOptions o = in;
  if (o.height == 0) o.height = o.mode == SynthMode::Void ? 240 : 192;
  if (o.width == 0) o.width = o.mode == SynthMode::Void ? 320 : 640;
  if (o.height < 8 || o.width < 8 || o.height > 4096 || o.width > 4096)
    throw std::invalid_argument("--height/--width: image size must be within 8..4096, got " + std::to_string(o.height) +
                                "x" + std::to_string(o.width));
  if (o.n_train < 0 || o.n_val < 0 || o.n_test < 0)
    throw std::invalid_argument("--n_train/--n_val/--n_test: counts must be non-negative");
  if (o.samples_per_sequence < 1) throw std::invalid_argument("--samples_per_sequence: must be at least 1");
  if (o.n_points.empty()) o.n_points = {std::max(1, int(std::lround(0.005 * o.height * o.width)))};
  for (int p : o.n_points)
    if (p < 1 || p > o.height * o.width)
      throw std::invalid_argument("--n_points: " + std::to_string(p) + " is outside 1.." + std::to_string(o.height * o.width));
  if (!(o.sparse_noise >= 0 && o.sparse_noise < 1)) throw std::invalid_argument("--sparse_noise: must be in [0, 1)");
  if (!(o.baseline > 0)) throw std::invalid_argument("--baseline: must be positive");
  if (o.lidar.lines < 1 || o.lidar.lines > 1024) throw std::invalid_argument("--lidar_lines: must be within 1..1024");
  if (!(o.lidar.density > 0 && o.lidar.density < 1)) throw std::invalid_argument("--lidar_density: must be in (0, 1)");
  return o;
}

VoidSample make_void_sample(const SynthOptions& o, Split split, int index) {
  const int S = o.samples_per_sequence;
  Sequence seq = sequence_for(o, split, index / S);
  const int k = index % S;
  VoidSample s;
  s.sequence = std::string(split_name(split)) + "_room_" + padded(index / S, 4);
  s.frame = padded(k, 6);
  s.K = synth_intrinsics(o.mode, o.height, o.width);
  const double t = seq.time(k);
  const double times[3] = {t - seq.delta, t, t + seq.delta};
  Rigid pose[3];
  RenderOptions ro = render_options(o);
  for (int f = 0; f < 3; ++f) {
    pose[f] = seq.trajectory.camera_to_world(times[f]);
    if (f == 1 || split == Split::Train) s.frames[f] = render(seq.scene, View{o.height, o.width, s.K, pose[f]}, ro);
  }
  s.to_prev = relative_pose(pose[1], pose[0]);
  s.to_next = relative_pose(pose[1], pose[2]);
  Rng rng = sample_rng(o, split, index, "synth-vio");
  for (int n : o.n_points) s.sparse.push_back(vio_sparse_depth(s.frames[1], n, rng, o.sparse_noise));
  return s;
}

KittiSample make_kitti_sample(const SynthOptions& o, Split split, int index) {
  const int S = o.samples_per_sequence;
  Sequence seq = sequence_for(o, split, index / S);
  const int k = index % S;
  KittiSample s;
  s.drive = std::string("synth_") + split_name(split) + "_drive_" + padded(index / S, 4) + "_sync";
  s.frame = padded(k, 10);
  s.K = synth_intrinsics(o.mode, o.height, o.width);
  s.baseline = o.baseline;
  const double t = seq.time(k);
  const double times[3] = {t - seq.delta, t, t + seq.delta};
  const Rigid left_to_right_offset{Mat3{}, Vec3{o.baseline, 0, 0}};  // right camera at +B along the left x axis
  Rigid pl[3], pr[3];
  RenderOptions ro = render_options(o);
  const bool train = split == Split::Train;
  for (int f = 0; f < 3; ++f) {
    pl[f] = seq.trajectory.camera_to_world(times[f]);
    pr[f] = pl[f] * left_to_right_offset;
    if (f == 1 || train) s.left[f] = render(seq.scene, View{o.height, o.width, s.K, pl[f]}, ro);
    if (train) s.right[f] = render(seq.scene, View{o.height, o.width, s.K, pr[f]}, ro);
  }
  s.left_to_prev = relative_pose(pl[1], pl[0]);
  s.left_to_next = relative_pose(pl[1], pl[2]);
  s.right_to_prev = relative_pose(pr[1], pr[0]);
  s.right_to_next = relative_pose(pr[1], pr[2]);
  View left{o.height, o.width, s.K, pl[1]}, right{o.height, o.width, s.K, pr[1]};
  std::vector<Vec3> scan = lidar_scan_for_density(seq.scene, left, o.lidar);
  s.sparse_left = project_points(scan, left, o.lidar.max_depth);
  if (train) s.sparse_right = project_points(scan, right, o.lidar.max_depth);
  return s;
}

void write_synth_dataset(const SynthOptions& in) {
  SynthOptions o = resolve(in);
  if (o.output_path.empty()) throw std::invalid_argument("--output_path: required");
  fs::path root = fs::absolute(o.output_path).lexically_normal();
  fs::create_directories(root);
  write_text(root / "synth_info.txt", options_text(o, root));
  Lists lists(root);
  using Clock = std::chrono::steady_clock;
  for (Split split : {Split::Train, Split::Val, Split::Test}) {
    const int n = split_size(o, split);
    if (n == 0) continue;
    auto start = Clock::now();
    auto last = start;
    int done = 0;
    std::mutex mu;
    std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (error) continue;
      }
      try {
        if (o.mode == SynthMode::Void) write_void_sample(o, split, i, n, root, lists);
        else write_kitti_sample(o, split, i, n, root, lists);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        continue;
      }
      std::lock_guard<std::mutex> lock(mu);
      ++done;
      auto now = Clock::now();
      if (o.progress && (done == n || now - last > std::chrono::seconds(1))) {
        last = now;
        double sec = std::chrono::duration<double>(now - start).count();
        std::fprintf(stderr, "synth: %s %d/%d  %.1f s elapsed, ETA %.1f s\n", split_name(split), done, n, sec,
                     sec / done * (n - done));
      }
    }
    if (error) std::rethrow_exception(error);
    for (int j = 0; j * o.samples_per_sequence < n; ++j) write_sequence_files(o, split, j, root);
  }
  lists.write();
}

}  // namespace mondi::synth
