// `mondi simulate-sparse`: turns RGB-D frames (image + dense depth) into an evaluation set with simulated
// sparse depth: VIO-style corner points, LiDAR-style scan lines or uniform points; the dense depth
// becomes the ground truth. Writes 16-bit PNGs (metres x 256) and index-aligned lists.
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/png.h"
#include "engine/image_file.h"
#include "tools/command.h"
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
               "<output_path>/{sparse_depth,ground_truth}/NNNNNN-<name>.png and the lists <output_path>/{image,\n"
               "sparse_depth,ground_truth}.txt (image entries are the input image paths, made absolute).");
  std::string image_list, depth_list, out_dir, pattern, root;
  double scale = 1000, top = 0.33, keep = 0.7;
  int n_points = 1500, min_dist = 5, lines = 64, seed = 0;
  f.add_string("--image_path", "list of RGB images", &image_list, "", true);
  f.add_string("--depth_path", "list of dense depth PNGs (16-bit)", &depth_list, "", true);
  f.add_double("--depth_scale", "PNG value per metre of the dense depth (1000: mm, 5000: TUM, 256: reference)",
               &scale, 1000, mondi::cli::above(0, 1e7));
  f.add_string("--pattern", "corners (VIO, ~VOID) | lidar (scan lines) | uniform", &pattern, "corners");
  f.add_int("--n_points", "points per frame (corners, uniform)", &n_points, 1500, mondi::cli::between(1, 1e7));
  f.add_int("--min_distance", "minimum distance between corners, px", &min_dist, 5, mondi::cli::between(0, 1e4));
  f.add_int("--lines", "scan lines (lidar)", &lines, 64, mondi::cli::between(1, 1e4));
  f.add_double("--top_fraction", "first scanned row as a fraction of the height (lidar)", &top, 0.33, mondi::cli::between(0, 0.999));
  f.add_double("--keep", "probability a pixel of a scan line has a point (lidar)", &keep, 0.7, mondi::cli::above(0, 1));
  f.add_int("--seed", "random seed (lidar, uniform)", &seed, 0, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_string("--output_path", "output folder", &out_dir, "", true);
  f.add_string("--root", "folder that relative paths in the lists resolve against (default: cwd)", &root, "");
  if (!f.parse(args)) return f.exit_code();
  if (pattern != "corners" && pattern != "lidar" && pattern != "uniform")
    throw std::invalid_argument("--pattern: expected corners, lidar or uniform, got '" + pattern + "'");
  data::PathList images = data::read_path_list(image_list, root), depths = data::read_path_list(depth_list, root);
  data::check_aligned(images, depths);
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
    Tensor sp = pattern == "corners" ? eval::simulate_corner_sparse(im, gt, n_points, min_dist)
                : pattern == "lidar" ? eval::simulate_lidar_sparse(gt, lines, top, keep, uint64_t(seed) + i)
                                     : eval::simulate_uniform_sparse(gt, n_points, uint64_t(seed) + i);
    char name[24];
    std::snprintf(name, sizeof name, "%06zu-", i);
    const std::string base = name + fs::path(images.paths[i]).stem().string() + ".png";
    const std::string sp_path = (fs::path(out_dir) / "sparse_depth" / base).string();
    const std::string gt_path = (fs::path(out_dir) / "ground_truth" / base).string();
    data::write_depth(sp_path, sp);
    data::write_depth(gt_path, gt);
    il.push_back(fs::absolute(images.paths[i]).lexically_normal().string());
    sl.push_back(sp_path);
    gl.push_back(gt_path);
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
