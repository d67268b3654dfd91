// `mondi teachers`: runs the classical teachers on every frame of a set of path lists and writes their
// outputs in the reference layout (docs/reference-behaviour.md §Files, §VOID layout, §KITTI layout), or checks existing teacher lists.
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/autograd.h"
#include "engine/file_writer.h"
#include "engine/process_group.h"
#include "engine/sample_tree.h"
#include "model/depth_net_io.h"
#include "model/teachers/teacher.h"
#include "model/teachers/teacher_output.h"
#include "tools/command.h"
#include "tools/flags.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"
#include "train/progress.h"

namespace {

namespace fs = std::filesystem;
using namespace mondi;

// The centre frame of a [t-δ | t | t+δ] triplet, or the image itself when it has the depth's width.
Tensor centre_frame(const std::string& path, int64_t H, int64_t W) {
  Tensor im = data::read_image(path);
  if (im.dim(0) != H)
    throw std::runtime_error(path + ": image height " + std::to_string(im.dim(0)) + " differs from the sparse depth's " +
                             std::to_string(H));
  if (im.dim(1) == W) return im;
  if (im.dim(1) != 3 * W)
    throw std::runtime_error(path + ": image width " + std::to_string(im.dim(1)) + " is neither the sparse depth's " +
                             std::to_string(W) + " nor a triplet of it (" + std::to_string(3 * W) + ")");
  Tensor c = Tensor::empty({H, W, 3});
  const float* s = im.data<float>();
  float* d = c.data<float>();
  for (int64_t y = 0; y < H; ++y)
    for (int64_t x = 0; x < W * 3; ++x) d[(y * W) * 3 + x] = s[(y * 3 * W + W) * 3 + x];
  return c;
}

int run_check(const std::vector<std::string>& lists, const std::string& sparse_list, const std::string& root, bool mask) {
  if (sparse_list.empty()) throw mondi::cli::UsageError("--check needs --sparse_depth_path (the sizes to match)");
  data::PathList sparse = data::read_path_list(sparse_list, root);
  int64_t total_bad = 0;
  for (const auto& lf : lists) {
    data::PathList tl = data::read_path_list(lf, root);
    data::check_aligned(sparse, tl);
    int64_t bad = 0, masked = 0, low = 0;
    for (std::size_t i = 0; i < tl.size(); ++i) {
      try {
        Tensor z = data::read_depth(sparse.paths[i]);
        teachers::TeacherMapReport r;
        teachers::load_teacher_map(tl.paths[i], int(z.dim(0)), int(z.dim(1)),
                                   mask ? teachers::TeacherMapPolicy::Mask : teachers::TeacherMapPolicy::Reject, &r);
        if (r.n_nan || r.n_inf || r.n_negative) {
          ++masked;
          std::fprintf(stderr, "%s: %s\n", tl.where(i).c_str(), r.summary().c_str());
        }
        if (r.n_valid * 2 < r.n_pixels) {
          ++low;
          std::fprintf(stderr, "%s: warning: only %s\n", tl.where(i).c_str(), r.summary().c_str());
        }
      } catch (const std::exception& e) {
        ++bad;
        std::fprintf(stderr, "%s: rejected: %s\n", tl.where(i).c_str(), e.what());
      }
    }
    std::printf("%s: %zu maps, %lld rejected, %lld masked, %lld under 50%% valid\n", lf.c_str(), tl.size(),
                (long long)bad, (long long)masked, (long long)low);
    total_bad += bad;
  }
  return total_bad ? 1 : 0;
}

int run(const std::vector<std::string>& args) {
  cli::Flags f("mondi teachers",
               "Writes classical teacher outputs (16-bit PNG, metres x 256) for every frame of the lists, one output list\n"
               "per teacher; or, with --check, validates teacher lists (NaN, inf, negative, all-zero, size mismatch).\n"
               "Methods: nearest, ip_basic, ip_basic_vio, geodesic, harmonic, or all. Training triplets (image width 3W)\n"
               "use the centre frame. Outputs: <output_path>/<method>/<sparse path relative to the lists' common folder,\n"
               "without 'sparse_depth' folders>; lists: <output_list_prefix>-<method>.txt (default <output_path>/<method>.txt).\n"
               "Input list entries are relative to the dataset root (--root, or found from each list as for every\n"
               "command). The written lists name the outputs relative to that root when the list and the outputs lie\n"
               "under it (so they resolve the same way and the tree can be moved), else by absolute path.\n"
               "--checkpoint adds a trained model of this project (mondi train) as one more teacher, named\n"
               "--checkpoint_name; it needs --image_path and --intrinsics_path.\n"
               "Under mpirun -np P the frames are split over the processes; the files are those one process writes.");
  std::vector<std::string> methods, check;
  std::string image_list, sparse_list, K_list, out_dir, list_prefix, root;
  bool mask = false, skip_existing = false;
  f.add_strings("--method", "teachers to run (names or 'all')", &methods, {});
  f.add_string("--image_path", "list of RGB images or [t-d | t | t+d] triplets", &image_list, "");
  f.add_string("--sparse_depth_path", "list of sparse depth PNGs (metres x 256)", &sparse_list, "");
  f.add_string("--intrinsics_path", "list of K files (.npy or .txt); optional, checked when given", &K_list, "");
  f.add_string("--output_path", "folder for the teacher outputs", &out_dir, "");
  f.add_string("--output_list_prefix", "write lists as <prefix>-<method>.txt", &list_prefix, "");
  f.add_string("--root", data::kRootFlagHelp, &root, "");
  f.add_bool("--skip_existing", "keep output files that already exist (resume an interrupted run)", &skip_existing, false);
  f.add_strings("--check", "teacher lists to validate against --sparse_depth_path instead of generating", &check, {});
  f.add_bool("--mask", "with --check: mask NaN/inf/negative pixels (report them) instead of rejecting the map", &mask,
             false);
  std::string ckpt, ckpt_name;
  f.add_string("--checkpoint", "a trained checkpoint of this project to run as a teacher", &ckpt, "");
  f.add_string("--checkpoint_name", "method name (output folder and list suffix) of the --checkpoint teacher", &ckpt_name,
               "checkpoint");
  if (!f.parse(args)) return f.exit_code();
  if (!check.empty()) return run_check(check, sparse_list, root, mask);

  if (methods.empty() && ckpt.empty())
    throw mondi::cli::UsageError("--method: give at least one teacher (or 'all'), --checkpoint, or --check");
  if (sparse_list.empty()) throw mondi::cli::UsageError("--sparse_depth_path is required");
  if (out_dir.empty()) throw mondi::cli::UsageError("--output_path is required");
  std::vector<const teachers::TeacherInfo*> run_list;
  for (const auto& m : methods) {
    if (m == "all")
      for (const auto& t : teachers::teacher_registry()) run_list.push_back(&t);
    else
      run_list.push_back(&teachers::find_teacher(m));
  }
  // A trained depth network as a teacher: image/255, raw sparse depth, v = 1[z > 0], K; batch 1.
  std::unique_ptr<model::DepthNet> net;
  teachers::TeacherInfo net_teacher;
  if (!ckpt.empty()) {
    if (K_list.empty()) throw mondi::cli::UsageError("--checkpoint needs --intrinsics_path");
    net = model::load_depth_net(ckpt);
    net_teacher.name = ckpt_name;
    net_teacher.summary = "trained checkpoint " + ckpt;
    net_teacher.needs_image = true;
    net_teacher.run = [&net](const Tensor& z, const Tensor& image, const Tensor& K) {
      const int64_t H = z.dim(0), W = z.dim(1);
      Tensor im = Tensor::empty({1, H, W, 3}), zz = Tensor::empty({1, H, W, 1}), v = Tensor::empty({1, H, W, 1});
      const Tensor img = image.to(DType::F32), zf = z.to(DType::F32), Kf = K.to(DType::F32);
      for (int64_t i = 0; i < H * W * 3; ++i) im.data<float>()[i] = img.data<float>()[i] / 255.0f;
      for (int64_t i = 0; i < H * W; ++i) {
        zz.data<float>()[i] = zf.data<float>()[i];
        v.data<float>()[i] = zf.data<float>()[i] > 0 ? 1.0f : 0.0f;
      }
      NoGrad ng;
      Var d = net->forward(constant(im), constant(zz), constant(v), Kf.reshape({1, 3, 3}));
      return d.value().reshape({H, W}).clone();
    };
    run_list.push_back(&net_teacher);
  }
  bool need_image = false;
  for (auto* t : run_list) need_image = need_image || t->needs_image;
  if (need_image && image_list.empty()) throw mondi::cli::UsageError("--image_path is required by the chosen teachers");

  data::PathList sparse = data::read_path_list(sparse_list, root), images, Ks;
  if (!image_list.empty()) {
    images = data::read_path_list(image_list, root);
    data::check_aligned(sparse, images);
  }
  if (!K_list.empty()) {
    Ks = data::read_path_list(K_list, root);
    data::check_aligned(sparse, Ks);
  }
  const std::vector<std::string> rel = teachers::teacher_output_names(sparse.paths);
  // Output names and folders first, in list order (folders created and cleaned once, sequentially).
  std::map<std::string, std::vector<std::string>> written;
  std::vector<std::vector<std::string>> outputs(sparse.size());  // per frame, per teacher
  std::set<std::string> cleaned;
  // With several processes (mpirun), each makes the frames rank_slice(frames) and rank 0 alone cleans
  // folders and writes the lists, so the files are those one process writes.
  const ProcessGroup& pg = ProcessGroup::world();
  // The written lists' entries: relative to the dataset root of the input lists when both the list file and
  // the outputs lie under it (so the list resolves like the inputs, and the tree can be moved), else absolute.
  auto list_file = [&](const std::string& method) {
    return list_prefix.empty() ? (fs::path(out_dir) / (method + ".txt")).string() : list_prefix + "-" + method + ".txt";
  };
  const fs::path root_abs = fs::absolute(sparse.root).lexically_normal();
  auto under_root = [&](const fs::path& p) {
    const fs::path r = fs::absolute(p).lexically_normal().lexically_relative(root_abs);
    return !r.empty() && *r.begin() != "..";
  };
  std::map<std::string, bool> list_under_root;
  for (auto* t : run_list) list_under_root[t->name] = under_root(list_file(t->name));
  for (std::size_t i = 0; i < sparse.size(); ++i)
    for (auto* t : run_list) {
      const std::string out = (fs::path(out_dir) / t->name / rel[i]).string();
      const std::string entry = list_under_root[t->name] && under_root(out)
                                    ? fs::absolute(out).lexically_normal().lexically_relative(root_abs).generic_string()
                                    : fs::absolute(out).lexically_normal().string();
      written[t->name].push_back(entry);
      outputs[i].push_back(out);
      const std::string folder = fs::path(out).parent_path().string();
      if (cleaned.insert(folder).second) {
        fs::create_directories(folder);
        if (pg.rank() == 0) remove_stale_temps(folder);  // left by an interrupted earlier run
      }
    }
  // Frames in parallel: each frame is a pure function of its inputs, so the files are byte-identical
  // for any thread count. The kernels inside a teacher then run on the calling thread alone.
  // On a failure the frames after it are skipped; the error reported is the first failing frame's.
  pg.barrier();  // no process writes before rank 0 has cleaned
  const SampleRange mine = rank_slice(int64_t(sparse.size()), pg.size(), pg.rank());
  const int64_t n_frames = mine.hi;
  std::vector<std::string> errors(sparse.size());
  std::atomic<int64_t> first_failed{n_frames}, done{0};
  int64_t shown = 0;  // guarded by the critical section
  train::Progress progress("teachers", mine.size());
  const bool talk = pg.rank() == 0;
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t fi = mine.lo; fi < n_frames; ++fi) {
    if (fi > first_failed.load()) continue;
    const std::size_t i = std::size_t(fi);
    try {
      Tensor z = data::read_depth(sparse.paths[i]), image, K;
      if (!images.empty()) image = centre_frame(images.paths[i], z.dim(0), z.dim(1));
      if (!Ks.empty()) {
        data::Mat3 k = data::read_intrinsics(Ks.paths[i]);
        K = Tensor::from({3, 3}, std::vector<double>(k.begin(), k.end()));
      }
      for (std::size_t m = 0; m < run_list.size(); ++m) {
        const auto* t = run_list[m];
        if (skip_existing && fs::exists(outputs[i][m])) continue;
        teachers::save_teacher_map(outputs[i][m], t->run(z, t->needs_image ? image : Tensor(), K));
      }
    } catch (const std::exception& e) {
      errors[i] = sparse.where(i) + " (" + sparse.paths[i] + "): " + e.what();
      for (int64_t f = first_failed.load(); fi < f && !first_failed.compare_exchange_weak(f, fi);) {
      }
    }
    const int64_t d = ++done;
#pragma omp critical(mondi_teachers_progress)
    if (d > shown && talk) progress.update(shown = d);
  }
  if (first_failed.load() < n_frames) throw std::runtime_error(errors[std::size_t(first_failed.load())]);
  if (talk) progress.finish();
  pg.barrier();  // every frame of every process is on disk
  if (pg.rank() != 0) return 0;
  for (auto* t : run_list) {
    const std::string lf = list_file(t->name);
    if (fs::path(lf).has_parent_path()) fs::create_directories(fs::path(lf).parent_path());
    data::write_path_list(lf, written[t->name]);
    std::printf("%s: %zu maps, list %s\n", t->name.c_str(), written[t->name].size(), lf.c_str());
  }
  return 0;
}

cli::Register reg{"teachers", "classical teacher outputs for path lists (nearest, IP-Basic, geodesic, harmonic); --check",
                  run, true};

}  // namespace
