// `mondi import-lidar`: KITTI Velodyne scans + calibration -> the KITTI depth-completion layout
// (train/data/import_lidar.h, docs/import-lidar.md).
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "tools/command.h"
#include "tools/flags.h"
#include "train/data/import_lidar.h"

namespace {

int usage_error(const std::string& what) {
  std::fprintf(stderr, "mondi import-lidar: %s\n", what.c_str());
  return 2;
}

int run(const std::vector<std::string>& args) {
  mondi::cli::Flags f(
      "mondi import-lidar",
      "Projects KITTI Velodyne scans (.bin: float32 x, y, z, reflectance per point) into the camera and writes\n"
      "the KITTI depth-completion layout under --output: <seq>/image_0c/N.png (the image, copied),\n"
      "<seq>/proj_depth/velodyne_raw/image_0c/N.png (16-bit, metres x 256, 0 = no point), with --ground_truth\n"
      "also <seq>/proj_depth/groundtruth/image_0c/N.png, <seq>/intrinsics/..., and index-aligned lists\n"
      "<prefix>_{image,sparse_depth,intrinsics[,ground_truth]}.txt whose entries are relative to --output\n"
      "(the folder holding the lists, which every command takes as the dataset root by default).\n"
      "Layouts: raw (a date folder with calib_cam_to_cam.txt, calib_velo_to_cam.txt and\n"
      "<drive>_sync/{velodyne_points,image_0c,oxts}/data/, or one <drive>_sync folder) and object\n"
      "(velodyne/, image_2/, image_3/, calib/ with one calibration file per frame).\n"
      "Pixel = P_rect_0c . R_rect_00 . [R|T]_velo_to_cam . X; each pixel keeps its nearest point.\n"
      "See docs/import-lidar.md.");
  mondi::data::LidarImportOptions o;
  int seed = 1;
  bool quiet = false;
  f.add_string("--input", "date folder or <drive>_sync folder (raw), or the object-benchmark split folder", &o.input, "", true);
  f.add_string("--output", "output folder = dataset root (created if missing)", &o.output, "", true);
  f.add_string("--layout", "auto, raw or object (auto: calib_cam_to_cam.txt or velodyne_points/ = raw; velodyne/ + calib/ = object)", &o.layout, "auto");
  f.add_string("--drive", "raw: import only this <drive>_sync folder of the date folder (default: every one)", &o.drive, "");
  f.add_string("--sequence", "object: output folder name (default: the input folder's name)", &o.sequence, "");
  f.add_string("--list_prefix", "list files are <prefix>_image.txt, <prefix>_sparse_depth.txt, ...", &o.list_prefix, "kitti");
  f.add_int("--camera", "colour camera: 2 (left, image_02 / image_2) or 3 (right)", &o.camera, 2, mondi::cli::between(2, 3));
  f.add_double("--min_depth", "metres; projected points nearer than this are dropped", &o.min_depth, 0.1, mondi::cli::above(0, 255));
  f.add_double("--max_depth",
               "metres; projected points farther than this are dropped (100 = the KITTI evaluation bound; at most "
               "255, the 16-bit PNG limit)",
               &o.max_depth, 100, mondi::cli::above(0, 255));
  f.add_string("--ground_truth",
               "none, accumulate (the +-N neighbouring scans moved with the OXTS poses, occlusion-filtered; raw only) "
               "or holdout (a random share of the scan's points, removed from the sparse input)",
               &o.ground_truth, "none");
  f.add_int("--accumulate", "accumulate: N, scans id-N .. id+N", &o.accumulate, 5, mondi::cli::between(1, 100));
  f.add_int("--occlusion_radius", "accumulate: the occlusion window is (2r+1)x(2r+1) pixels", &o.occlusion_radius, 2,
            mondi::cli::between(0, 50));
  f.add_double("--occlusion_margin",
               "accumulate: a depth d is dropped when the window holds a depth below (1 - margin) d",
               &o.occlusion_margin, 0.1, mondi::cli::between(0, 0.99));
  f.add_double("--holdout_fraction", "holdout: probability that a projected point goes to ground truth",
               &o.holdout_fraction, 0.1, mondi::cli::above(0, 0.99));
  f.add_int("--seed", "holdout: seed of the draw (stream lidar_holdout, counter = point index)", &seed, 1,
            mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_bool("--quiet", "no summary output", &quiet, false);
  if (!f.parse(args)) return f.exit_code();
  if (o.layout != "auto" && o.layout != "raw" && o.layout != "object")
    return usage_error("--layout must be auto, raw or object (got '" + o.layout + "')");
  if (o.ground_truth != "none" && o.ground_truth != "accumulate" && o.ground_truth != "holdout")
    return usage_error("--ground_truth must be none, accumulate or holdout (got '" + o.ground_truth + "')");
  if (!(o.max_depth > o.min_depth)) return usage_error("--max_depth must be greater than --min_depth");
  for (const char* flag : {"--accumulate", "--occlusion_radius", "--occlusion_margin"})
    if (f.was_set(flag) && o.ground_truth != "accumulate")
      return usage_error(std::string(flag) + " applies only with --ground_truth accumulate");
  for (const char* flag : {"--holdout_fraction", "--seed"})
    if (f.was_set(flag) && o.ground_truth != "holdout")
      return usage_error(std::string(flag) + " applies only with --ground_truth holdout");
  o.seed = uint64_t(seed);
  mondi::data::LidarImportResult r;
  try {
    r = mondi::data::import_lidar(o);
  } catch (const mondi::data::OptionError& e) {
    std::fprintf(stderr, "mondi %s\n", e.what());  // "import-lidar: ..."
    return 2;
  } catch (const std::exception& e) {
    const std::string what = e.what();
    std::fprintf(stderr, "mondi %s%s\n", what.rfind("import-lidar: ", 0) == 0 ? "" : "import-lidar: ", what.c_str());
    return 1;
  }
  if (r.n_frames_without_points > 0)
    std::fprintf(stderr, "mondi import-lidar: warning: %lld frame(s) got no sparse point (check the calibration and --camera)\n",
                 (long long)r.n_frames_without_points);
  if (!quiet) {
    const double n = double(r.n_frames);
    std::printf("import-lidar: %s layout, %lld sequence(s), %lld frames, camera %d -> %s\n", r.layout.c_str(),
                (long long)r.n_sequences, (long long)r.n_frames, o.camera, o.output.c_str());
    std::printf("  %.1f sparse points per frame", double(r.n_sparse_points) / n);
    if (o.ground_truth != "none")
      std::printf(", %.1f ground-truth points per frame (%s)", double(r.n_ground_truth_points) / n, o.ground_truth.c_str());
    std::printf("\n");
    for (const auto& l : r.lists) std::printf("  %s\n", l.c_str());
  }
  return 0;
}

mondi::cli::Register reg{"import-lidar", "KITTI Velodyne scans + calibration -> KITTI depth-completion layout", run};

}  // namespace
