// `mondi synth`: writes the project's built-in synthetic dataset (train/synth/write_dataset.h).
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "tools/command.h"
#include "tools/flags.h"
#include "train/synth/write_dataset.h"

namespace {

int run(const std::vector<std::string>& args) {
  using mondi::synth::SynthMode;
  mondi::cli::Flags f("mondi synth",
                      "Renders procedural scenes into a VOID-like (indoor rooms, VIO sparse points) or KITTI-like\n"
                      "(street, stereo pair, LiDAR scan lines) dataset with ground-truth depth and true relative poses.\n"
                      "List files hold absolute paths; see <output_path>/synth_info.txt for the settings used.");
  mondi::synth::SynthOptions o;
  std::string mode;
  int seed = 0, lidar_lines = 0;
  double lidar_density = 0, max_depth = 0;
  bool quiet = false;
  f.add_string("--output_path", "folder to write (created if missing)", &o.output_path, "", true);
  f.add_string("--mode", "void (indoor, VIO points) or kitti (street, stereo, LiDAR)", &mode, "void");
  f.add_int("--seed", "random seed; the same seed gives identical files", &seed, 0, mondi::cli::between(0, mondi::cli::kIntMax));
  f.add_int("--n_train", "training samples (image triplets)", &o.n_train, 100, mondi::cli::between(0, 1e7));
  f.add_int("--n_val", "validation samples (single frames)", &o.n_val, 20, mondi::cli::between(0, 1e7));
  f.add_int("--n_test", "test samples (single frames)", &o.n_test, 20, mondi::cli::between(0, 1e7));
  f.add_int("--height", "image height (0: 240 for void, 192 for kitti)", &o.height, 0, mondi::cli::between(16, 16384).or_value(0));
  f.add_int("--width", "image width (0: 320 for void, 640 for kitti)", &o.width, 0, mondi::cli::between(16, 16384).or_value(0));
  f.add_ints("--n_points", "void: sparse points per image, one dataset variant per value, e.g. 150 500 1500 "
             "(default: 0.5% of the pixels)", &o.n_points, {}, mondi::cli::between(1, 1e7));
  f.add_double("--sparse_noise", "void: relative std-dev of the sparse depth noise", &o.sparse_noise, 0.0, mondi::cli::between(0, 1));
  f.add_int("--samples_per_sequence", "samples per room / drive", &o.samples_per_sequence, 20, mondi::cli::between(1, 1e6));
  f.add_double("--baseline", "kitti: stereo baseline in metres", &o.baseline, 0.54, mondi::cli::above(0, 10));
  f.add_int("--lidar_lines", "kitti: LiDAR scan lines", &lidar_lines, 64, mondi::cli::between(1, 1e4));
  f.add_double("--lidar_density", "kitti: fraction of pixels with a LiDAR point", &lidar_density, 0.05, mondi::cli::above(0, 1));
  f.add_double("--max_depth", "kitti: depths beyond this are missing (metres)", &max_depth, 80.0, mondi::cli::above(0, 1e4));
  f.add_bool("--antialias", "extra sub-pixel rays at edges and fine texture", &o.antialias, true);
  f.add_int("--preview", "write preview/<split>_<i>.png (image | depth | sparse) for the first N samples of each split",
            &o.preview, 0, mondi::cli::between(0, 1e6));
  f.add_bool("--quiet", "no progress output", &quiet, false);
  if (!f.parse(args)) return f.exit_code();
  if (mode == "void") o.mode = SynthMode::Void;
  else if (mode == "kitti") o.mode = SynthMode::Kitti;
  else {
    std::fprintf(stderr, "mondi synth: --mode: expected void or kitti, got '%s'\n", mode.c_str());
    return 2;
  }
  if (seed < 0) {
    std::fprintf(stderr, "mondi synth: --seed: must be non-negative\n");
    return 2;
  }
  o.seed = uint64_t(seed);
  o.lidar.lines = lidar_lines;
  o.lidar.density = lidar_density;
  o.lidar.max_depth = max_depth;
  o.progress = !quiet;
  try {
    mondi::synth::write_synth_dataset(o);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "mondi synth: %s\n", e.what());
    return 2;
  }
  return 0;
}

mondi::cli::Register reg{"synth", "write a synthetic VOID- or KITTI-like dataset (rooms / streets, true poses)", run};

}  // namespace
