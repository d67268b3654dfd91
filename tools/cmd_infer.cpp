// `mondi infer`: dense depth from an RGB image, a sparse depth map and the intrinsics with a trained
// (or imported) depth network. Inputs/outputs follow docs/reference-behaviour.md §Files: RGB PNG, uint16 depth PNG
// with metres = value / 256 (0 = missing), intrinsics as a 3×3 text file or .npy.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>

#include "engine/colormap.h"
#include "engine/file_writer.h"
#include "engine/image_file.h"
#include "engine/npy.h"
#include "engine/png.h"
#include "model/depth_net_io.h"
#include "model/synthetic_weights.h"
#include "tools/command.h"
#include "tools/flags.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"
#include "train/summary_montage.h"

namespace {

using namespace mondi;
namespace fs = std::filesystem;



// 3×3 intrinsics (.npy or a text file of 9 numbers) as a [1][3][3] tensor; data::read_intrinsics
// rejects anything but a finite pinhole K.
Tensor read_intrinsics(const std::string& path) {
  const data::Mat3 m = data::read_intrinsics(path);
  std::vector<float> kf(m.begin(), m.end());
  return Tensor::from({1, 3, 3}, kf);
}

void write_ply(const std::string& path, const Tensor& depth_hw, const Tensor& rgb_hw3, const Tensor& K) {
  const int64_t H = depth_hw.dim(0), W = depth_hw.dim(1);
  std::vector<double> k = K.to_vector();
  const double fx = k[0], s = k[1], cx = k[2], fy = k[4], cy = k[5];
  const float* d = depth_hw.data<float>();
  const float* c = rgb_hw3.data<float>();
  int64_t n = 0;
  for (int64_t i = 0; i < H * W; ++i) n += d[i] > 0;
  std::ostringstream f;
  {
    f << "ply\nformat binary_little_endian 1.0\nelement vertex " << n
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nend_header\n";
    for (int64_t v = 0; v < H; ++v)
      for (int64_t u = 0; u < W; ++u) {
        const float z = d[v * W + u];
        if (!(z > 0)) continue;
        const double y = (double(v) - cy) / fy, x = (double(u) - cx - s * y) / fx;
        float xyz[3] = {float(x * z), float(y * z), z};
        uint8_t rgb[3];
        for (int j = 0; j < 3; ++j) rgb[j] = uint8_t(std::lround(std::clamp(c[(v * W + u) * 3 + j], 0.f, 255.f)));
        f.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
        f.write(reinterpret_cast<const char*>(rgb), sizeof rgb);
      }
  }
  write_file_atomic(path, f.str());
}

// <stem>_side_by_side.png of one frame (train/summary_montage.h frame_montage).
void write_side_by_side(const std::string& path, const std::string& name, const Tensor& image_nhw3,
                        const Tensor& sparse_hw, const Tensor& depth_hw, const std::string& ground_truth,
                        const std::vector<double>& color_range) {
  const int64_t H = depth_hw.dim(0), W = depth_hw.dim(1);
  train::FrameMaps fm;
  fm.image = image_nhw3.reshape({H, W, 3});
  fm.sparse = sparse_hw, fm.prediction = depth_hw;
  if (!ground_truth.empty()) {
    fm.ground_truth = read_depth_image(ground_truth);
    if (fm.ground_truth.dim(0) != H || fm.ground_truth.dim(1) != W)
      throw std::invalid_argument("ground truth " + ground_truth + " is " + shape_str(fm.ground_truth.shape()) +
                                  ", the prediction " + std::to_string(H) + "x" + std::to_string(W));
  }
  if (color_range.size() == 2) fm.range_lo = color_range[0], fm.range_hi = color_range[1];
  fm.title = name;
  write_png8(path, train::frame_montage(fm));
}

int run(const std::vector<std::string>& args) {
  cli::Flags f("mondi infer",
               "Dense depth from image + sparse depth + intrinsics. Writes <out>/<stem>_depth.png (uint16, m*256),\n"
               "<stem>_depth_color.png (turbo, near = red) and optionally <stem>.ply (coloured point cloud).\n"
               "<stem> is the image's path below the deepest folder holding every input image, without its\n"
               "extension (one image: its file name), so same-named images in different folders never collide.\n"
               "Lists: one path per line, '#' comments, no blank lines between entries.\n"
               "--side_by_side also writes <stem>_side_by_side.png: image | sparse points | predicted depth (| ground\n"
               "truth | error with --ground_truth_list), labelled, with colour bars; the depth colours span the\n"
               "2nd-98th percentile of that frame's depths (or --color_range).");
  std::vector<std::string> images, sparses, intrinsics;
  std::string image_list, sparse_list, intrinsics_list, checkpoint, output_dir, model, dataset, root;
  bool ply = false, synthetic = false, write_npy = false, side_by_side = false;
  std::string ground_truth_list;
  std::vector<std::string> ground_truths;
  std::vector<double> color_range;
  f.add_strings("--image", "RGB PNG file(s)", &images, {});
  f.add_strings("--sparse_depth", "sparse depth PNG file(s) (uint16, metres*256)", &sparses, {});
  f.add_strings("--intrinsics", "3x3 intrinsics (.txt with 9 numbers or .npy): one per image, or one for all", &intrinsics, {});
  f.add_string("--image_list", "text file with one image path per line", &image_list, "");
  f.add_string("--sparse_depth_list", "text file with one sparse depth path per line", &sparse_list, "");
  f.add_string("--intrinsics_list", "text file with one intrinsics path per line", &intrinsics_list, "");
  f.add_string("--root", data::kRootFlagHelp, &root, "");
  f.add_string("--checkpoint", "trained or imported .mondi checkpoint", &checkpoint, "");
  f.add_string("--output_dir", "folder for the outputs", &output_dir, "", true);
  f.add_bool("--ply", "also write a coloured point cloud per image", &ply, false);
  f.add_bool("--save_npy", "also write <stem>_depth.npy (float32 metres, unquantised)", &write_npy, false);
  f.add_doubles("--color_range", "depth range lo hi (m) of the colour map (default: range of each prediction)",
                &color_range, {}, mondi::cli::between(0, 1e4));
  f.add_bool("--side_by_side", "also write <stem>_side_by_side.png (image | sparse | prediction [| gt | error])",
             &side_by_side, false);
  f.add_string("--ground_truth_list", "with --side_by_side: one ground-truth depth PNG per image (adds gt and error)",
               &ground_truth_list, "");
  f.add_bool("--synthetic_weights", "no checkpoint: use the deterministic synthetic weights (testing only)", &synthetic, false);
  f.add_string("--model", "with --synthetic_weights: student | kbnet", &model, "student");
  f.add_string("--dataset", "with --synthetic_weights: void | kitti", &dataset, "void");
  if (!f.parse(args)) return f.exit_code();

  if (!image_list.empty()) images = data::read_path_list(image_list, root).paths;
  if (!sparse_list.empty()) sparses = data::read_path_list(sparse_list, root).paths;
  if (!intrinsics_list.empty()) intrinsics = data::read_path_list(intrinsics_list, root).paths;
  if (images.empty()) throw mondi::cli::UsageError("--image or --image_list is required");
  if (sparses.size() != images.size())
    throw mondi::cli::UsageError("--sparse_depth: " + std::to_string(sparses.size()) + " files for " +
                                std::to_string(images.size()) + " images");
  if (intrinsics.size() != 1 && intrinsics.size() != images.size())
    throw mondi::cli::UsageError("--intrinsics: give one file for all images or one per image (got " +
                                std::to_string(intrinsics.size()) + ")");
  if (!ground_truth_list.empty()) {
    if (!side_by_side) throw mondi::cli::UsageError("--ground_truth_list is used only with --side_by_side");
    ground_truths = data::read_path_list(ground_truth_list, root).paths;
    if (ground_truths.size() != images.size())
      throw mondi::cli::UsageError("--ground_truth_list: " + std::to_string(ground_truths.size()) + " files for " +
                                  std::to_string(images.size()) + " images");
  }
  if (!color_range.empty() && (color_range.size() != 2 || !(color_range[0] < color_range[1])))
    throw mondi::cli::UsageError("--color_range: expected two numbers lo < hi");

  std::unique_ptr<model::DepthNet> net;
  if (!checkpoint.empty()) {
    net = model::load_depth_net(checkpoint);
  } else if (synthetic) {
    model::Dataset d = model::parse_dataset(dataset);
    model::DepthNetConfig cfg = model == "kbnet" ? model::DepthNetConfig::kbnet(d) : model::DepthNetConfig::student(d);
    cfg.reference_intrinsics_bug = true;
    net = std::make_unique<model::DepthNet>(cfg);
    model::fill_synthetic_weights(net->params(), 0);
  } else {
    throw mondi::cli::UsageError("--checkpoint is required (or --synthetic_weights for testing)");
  }
  const std::vector<std::string> stems = data::frame_stems(images, "--image");
  fs::create_directories(output_dir);
  remove_stale_temps(output_dir);
  std::printf("model %s (%lld parameters), %zu image(s)\n", net->config().name.c_str(),
              (long long)net->params().trainable_numel(), images.size());

  for (std::size_t i = 0; i < images.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    Tensor rgb = read_rgb_image(images[i]);              // [H][W][3], 0..255
    Tensor sparse = read_depth_image(sparses[i]);        // [H][W], metres
    Tensor K = read_intrinsics(intrinsics.size() == 1 ? intrinsics[0] : intrinsics[i]);
    const int64_t H = rgb.dim(0), W = rgb.dim(1);
    if (sparse.dim(0) != H || sparse.dim(1) != W)
      throw std::invalid_argument("sparse depth " + sparses[i] + " is " + shape_str(sparse.shape()) + ", image " + images[i] +
                                  " is " + std::to_string(H) + "x" + std::to_string(W));
    Tensor image = Tensor::empty({1, H, W, 3});
    for (int64_t j = 0; j < H * W * 3; ++j) image.data<float>()[j] = rgb.data<float>()[j] / 255.f;
    Tensor z = sparse.reshape({1, H, W, 1}).clone(), v = Tensor::zeros({1, H, W, 1});
    int64_t n_points = 0;
    for (int64_t j = 0; j < H * W; ++j)
      if (z.data<float>()[j] > 0) v.data<float>()[j] = 1, ++n_points;
    if (n_points == 0) std::fprintf(stderr, "warning: %s has no valid sparse depth\n", sparses[i].c_str());
    Tensor depth;
    {
      NoGrad ng;
      depth = net->forward(constant(image), constant(z), constant(v), K).value().reshape({H, W});
    }
    double lo = 1e300, hi = -1e300;
    for (int64_t j = 0; j < H * W; ++j) lo = std::min(lo, double(depth.data<float>()[j])), hi = std::max(hi, double(depth.data<float>()[j]));
    const fs::path stem_path = fs::path(output_dir) / stems[i];
    if (stem_path.parent_path() != fs::path(output_dir)) {
      fs::create_directories(stem_path.parent_path());
      remove_stale_temps(stem_path.parent_path().string());
    }
    const std::string stem = stem_path.string();
    write_depth_png(stem + "_depth.png", depth);
    if (write_npy) mondi::save_npy(stem + "_depth.npy", depth);
    const double clo = color_range.empty() ? lo : color_range[0], chi = color_range.empty() ? std::max(hi, lo + 1e-6) : color_range[1];
    write_png8(stem + "_depth_color.png", colorize(depth, clo, chi, nullptr, true));
    if (ply) write_ply(stem + ".ply", depth, rgb, K);
    if (side_by_side) write_side_by_side(stem + "_side_by_side.png", stems[i], image, sparse, depth,
                                         ground_truths.empty() ? std::string() : ground_truths[i], color_range);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("[%zu/%zu] %s: %lldx%lld, %lld sparse points, depth [%.3f, %.3f] m, colour range [%.3f, %.3f] m, %.2f s\n",
                i + 1, images.size(), images[i].c_str(), (long long)H, (long long)W, (long long)n_points, lo, hi, clo,
                chi, secs);
    std::fflush(stdout);
  }
  return 0;
}

cli::Register reg{"infer", "dense depth (PNG, colour PNG, PLY) from image + sparse depth + K with a checkpoint", run};

}  // namespace
