// `mondi simulate-sparse`: turns RGB-D frames (image + dense depth) into an evaluation set with simulated
// sparse depth: VIO-style corner points, LiDAR-style scan lines or uniform points; the dense depth
// becomes the ground truth. Writes 16-bit PNGs (metres x 256) and index-aligned lists.
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/image_file.h"
#include "engine/png.h"
#include "tools/command.h"
#include "tools/corner_flags.h"
#include "tools/flags.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"
#include "train/eval/simulate_sparse.h"

namespace {

namespace fs = std::filesystem;
using namespace mondi;

int run(const std::vector<std::string>& args) {
  cli::Flags f("mondi simulate-sparse",
               "Samples sparse depth from dense RGB-D depth (the dense depth is kept as ground truth). Writes\n"
               "<output_path>/{image,sparse_depth,ground_truth}/NNNNNN-<name>.* (the images copied as they are) and the\n"
               "lists <output_path>/{image,sparse_depth,ground_truth}.txt, relative to <output_path>, so the folder is a\n"
               "dataset root that can be moved. Corners use the sampler of import-rgbd, with the same defaults.");
  std::string image_list, depth_list, out_dir, pattern, root;
  double scale = 1000, top = 0.33, keep = 0.7;
  int n_points = 1500, lines = 64, seed = 0;
  cli::CornerFlags corners;
  f.add_string("--image_path", "list of RGB images", &image_list, "", true);
  f.add_string("--depth_path", "list of dense depth PNGs (16-bit)", &depth_list, "", true);
  f.add_double("--depth_scale", "PNG value per metre of the dense depth (1000: mm, 5000: TUM, 256: reference)",
               &scale, 1000, mondi::cli::above(0, 1e7));
  f.add_string("--pattern", "corners (VIO, ~VOID) | lidar (scan lines) | uniform", &pattern, "corners");
  f.add_int("--n_points", "points per frame (corners, uniform)", &n_points, 1500, mondi::cli::between(1, 1e7));
  cli::add_corner_flags(f, &corners);
  f.add_int("--lines", "scan lines (lidar)", &lines, 64, mondi::cli::between(1, 1e4));
  f.add_double("--top_fraction", "first scanned row as a fraction of the height (lidar)", &top, 0.33, mondi::cli::between(0, 0.999));
  f.add_double("--keep", "probability a pixel of a scan line has a point (lidar)", &keep, 0.7, mondi::cli::above(0, 1));
  f.add_int("--seed", "random seed (lidar, uniform)", &seed, 0, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_string("--output_path", "output folder", &out_dir, "", true);
  f.add_string("--root", data::kRootFlagHelp, &root, "");
  if (!f.parse(args)) return f.exit_code();
  if (pattern != "corners" && pattern != "lidar" && pattern != "uniform")
    throw mondi::cli::UsageError("--pattern: expected corners, lidar or uniform, got '" + pattern + "'");
  if (!cli::finish_corner_flags(&corners, "mondi simulate-sparse")) return 2;
  corners.options.n_points = n_points;
  data::PathList images = data::read_path_list(image_list, root), depths = data::read_path_list(depth_list, root);
  data::check_aligned(images, depths);
  auto within_cap = [&](const Tensor& gt) { return data::samplable_depth(gt, corners.options.max_depth); };
  fs::create_directories(fs::path(out_dir) / "image");
  fs::create_directories(fs::path(out_dir) / "sparse_depth");
  fs::create_directories(fs::path(out_dir) / "ground_truth");
  std::vector<std::string> il, sl, gl;
  int64_t total = 0;
  for (std::size_t i = 0; i < images.size(); ++i) {
    Tensor im = data::read_image(images.paths[i]);
    Tensor gt = read_depth_image(depths.paths[i], scale);
    if (gt.dim(0) != im.dim(0) || gt.dim(1) != im.dim(1))
      throw std::runtime_error(depths.where(i) + ": depth " + shape_str(gt.shape()) + " and image " +
                               shape_str(im.shape()) + " differ in size");
    Tensor sp = pattern == "corners" ? data::corner_sparse_depth(im, gt, corners.options)
                : pattern == "lidar" ? eval::simulate_lidar_sparse(within_cap(gt), lines, top, keep, uint64_t(seed) + i)
                                     : eval::simulate_uniform_sparse(within_cap(gt), n_points, uint64_t(seed) + i);
    char name[24];
    std::snprintf(name, sizeof name, "%06zu-", i);
    const std::string stem = name + fs::path(images.paths[i]).stem().string();
    const std::string image_rel = "image/" + stem + fs::path(images.paths[i]).extension().string();
    const std::string sp_rel = "sparse_depth/" + stem + ".png", gt_rel = "ground_truth/" + stem + ".png";
    fs::copy_file(images.paths[i], fs::path(out_dir) / image_rel, fs::copy_options::overwrite_existing);
    data::write_depth((fs::path(out_dir) / sp_rel).string(), sp);
    data::write_depth((fs::path(out_dir) / gt_rel).string(), gt);
    il.push_back(image_rel);
    sl.push_back(sp_rel);
    gl.push_back(gt_rel);
    int64_t n = 0;
    for (double v : sp.to_vector()) n += v > 0;
    total += n;
    std::fprintf(stderr, "%s: %lld points (%.2f%%)\n", images.paths[i].c_str(), (long long)n,
                 100.0 * double(n) / double(sp.numel()));
  }
  data::write_path_list((fs::path(out_dir) / "image.txt").string(), il);
  data::write_path_list((fs::path(out_dir) / "sparse_depth.txt").string(), sl);
  data::write_path_list((fs::path(out_dir) / "ground_truth.txt").string(), gl);
  std::printf("%zu frames, %.0f points per frame on average; lists in %s\n", il.size(),
              double(total) / double(il.size()), out_dir.c_str());
  return 0;
}

cli::Register reg{"simulate-sparse", "sparse depth (VIO corners / LiDAR lines / uniform) from dense RGB-D depth", run};

}  // namespace
