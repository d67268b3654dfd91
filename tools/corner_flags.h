#pragma once
// The flags of the corner sampler (train/data/corner_points.h), one definition for every command that
// samples VIO-like points (import-rgbd, simulate-sparse), so both pick the same points by default.
#include <string>

#include "tools/flags.h"
#include "train/data/corner_points.h"

namespace mondi::cli {

struct CornerFlags {
  data::CornerOptions options;
  std::string window = "binomial";
};

// Adds --min_distance, --corner_window, --top_up and --max_point_depth (not --n_points: the commands
// count points differently).
void add_corner_flags(Flags& f, CornerFlags* c);
// Turns --corner_window into options.window; on a bad name prints "<program>: --corner_window: ..."
// and returns false (the command then exits with 2).
bool finish_corner_flags(CornerFlags* c, const char* program);

}  // namespace mondi::cli
