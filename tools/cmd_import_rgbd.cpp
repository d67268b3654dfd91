// `mondi import-rgbd`: converts a TUM / SUN3D (3DMatch) / plain RGB-D folder into the VOID layout
// (train/data/import_rgbd.h).
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "tools/command.h"
#include "tools/corner_flags.h"
#include "tools/flags.h"
#include "train/data/import_rgbd.h"

namespace {

int run(const std::vector<std::string>& args) {
  mondi::cli::Flags f("mondi import-rgbd",
                      "Converts an RGB-D sequence into the VOID layout: image triplets [t-d | t | t+d] where both\n"
                      "neighbours exist (train_*.txt), every frame as a single-frame test sample (test_*.txt; see\n"
                      "--singles), VIO-like sparse depth at\n"
                      "image corners, the dense depth as ground truth, K.npy/K.txt, relative poses when the input has\n"
                      "camera poses (train_pose.txt). Layouts: tum (rgb.txt, depth.txt, groundtruth.txt), sun3d\n"
                      "(frame-N.color.png, frame-N.depth.png, frame-N.pose.txt, camera-intrinsics.txt), plain\n"
                      "(N.png, N_depth.png; PPM/PGM too). Sparse points: the corner sampler shared with simulate-sparse.\n"
                      "List paths are relative to --output, where the lists are written, so the dataset can be moved.");
  mondi::data::ImportOptions o;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::string intrinsics;
  bool quiet = false;
  f.add_string("--input", "RGB-D folder", &o.input, "", true);
  f.add_string("--output", "output folder (created if missing)", &o.output, "", true);
  f.add_string("--format", "auto, tum, sun3d or plain", &o.format, "auto");
  f.add_string("--sequence", "sequence name under data/ (default: the input folder's name)", &o.sequence, "");
  f.add_int("--delta", "neighbour distance in frames for triplets (VOID uses 10 at 30 Hz)", &o.delta, 1, mondi::cli::between(1, 1e6));
  f.add_int("--n_points", "sparse points per frame (0: --density of the pixels)", &o.n_points, 0, mondi::cli::between(0, 1e7));
  f.add_double("--density", "fraction of pixels with a sparse point when --n_points is 0", &o.density, 0.005, mondi::cli::above(0, 1));
  f.add_ints("--nested_points",
             "smaller point counts also written, each the first k points of the same ranking (so a subset of the "
             "main points): sparse_depth_<k>/ and *_sparse_depth_<k>.txt, e.g. for teachers fed fewer points",
             &o.nested_points, {}, mondi::cli::between(1, 1e7));
  mondi::cli::CornerFlags corners;
  mondi::cli::add_corner_flags(f, &corners);
  f.add_double("--depth_scale", "raw depth value / scale = metres (0: the layout's unit: tum 5000, sun3d 1000; plain records none, so it needs this flag)", &o.depth_scale, 0, mondi::cli::above(0, 1e7).or_value(0));
  f.add_string("--intrinsics", "3x3 K file (.txt with 9 numbers or .npy), overrides camera-intrinsics.txt", &intrinsics, "");
  f.add_double("--fx", "focal length x (with --fy --cx --cy, overrides camera-intrinsics.txt)", &fx, 0, mondi::cli::above(0, 1e6).or_value(0));
  f.add_double("--fy", "focal length y", &fy, 0, mondi::cli::above(0, 1e6).or_value(0));
  f.add_double("--cx", "principal point x", &cx, 0, mondi::cli::between(-1e6, 1e6));
  f.add_double("--cy", "principal point y", &cy, 0, mondi::cli::between(-1e6, 1e6));
  f.add_double("--max_time_diff", "tum: largest rgb/depth/pose timestamp difference in seconds", &o.max_time_diff, 0.02, mondi::cli::above(0, 10));
  f.add_string("--singles",
               "which frames also become single-frame test samples: all (the test lists then share frames with the "
               "training triplets), unpaired (only frames without both neighbours: a disjoint split) or none",
               &o.singles, o.singles);
  f.add_bool("--quiet", "no summary output", &quiet, false);
  if (!f.parse(args)) return f.exit_code();
  if (!mondi::cli::finish_corner_flags(&corners, "mondi import-rgbd")) return 2;
  o.corners = corners.options;
  const bool any_k = f.was_set("--fx") || f.was_set("--fy") || f.was_set("--cx") || f.was_set("--cy");
  if (any_k) {
    if (!(fx > 0 && fy > 0) || !f.was_set("--cx") || !f.was_set("--cy")) {
      std::fprintf(stderr, "mondi import-rgbd: --fx, --fy (> 0), --cx and --cy must be given together\n");
      return 2;
    }
    if (!intrinsics.empty()) {
      std::fprintf(stderr, "mondi import-rgbd: give either --intrinsics or --fx/--fy/--cx/--cy, not both\n");
      return 2;
    }
    o.K = mondi::data::Mat3{fx, 0, cx, 0, fy, cy, 0, 0, 1};
  } else if (!intrinsics.empty()) {
    o.K = mondi::data::read_intrinsics(intrinsics);
  }
  mondi::data::ImportResult r;
  try {
    r = mondi::data::import_rgbd(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mondi %s\n", e.what());  // library messages start with "import-rgbd: "
    return 1;
  }
  for (const auto& w : r.warnings) std::fprintf(stderr, "mondi import-rgbd: warning: %s\n", w.c_str());
  if (!quiet) {
    const auto& K = r.sequence.K;
    std::printf("import-rgbd: %s layout, %zu frames, depth scale %g -> %s\n", r.sequence.format.c_str(),
                r.sequence.frames.size(), r.sequence.depth_scale, o.output.c_str());
    std::string poses = "poses written (train_pose.txt)";
    if (!r.wrote_poses)
      poses = r.n_triplets_posed == 0
                  ? "no poses"
                  : "no pose list: " + std::to_string(r.n_triplets - r.n_triplets_posed) + " of " +
                        std::to_string(r.n_triplets) + " triplets lack a pose for one of their frames, and " +
                        "--use_given_pose needs one for every triplet";
    std::printf("  %lld triplets, %lld single frames, %.1f sparse points per frame, %s\n", (long long)r.n_triplets,
                (long long)r.n_singles, double(r.n_points_total) / double(r.sequence.frames.size()), poses.c_str());
    std::printf("  K = [%g 0 %g; 0 %g %g; 0 0 1], median depth %.3f m\n", K[0], K[2], K[4], K[5], r.median_depth);
    for (const auto& l : r.lists) std::printf("  %s\n", l.c_str());
  }
  return 0;
}

mondi::cli::Register reg{"import-rgbd", "convert a TUM / SUN3D / plain RGB-D folder into the VOID layout", run};

}  // namespace
