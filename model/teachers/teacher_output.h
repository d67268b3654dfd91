#pragma once
// Teacher-output maps on disk (docs/reference-behaviour.md §Files, §VOID layout, §KITTI layout): 16-bit single-channel PNG with
// metres = value / 256, 0 = no prediction; also accepted for external teachers: .npy float arrays
// of shape [H][W] (or [1][H][W], [H][W][1]) in metres.
// check_teacher_map finds NaN, ±inf and negative values and either rejects the map
// (std::runtime_error naming the file) or masks those pixels to 0 (= no prediction); an all-zero
// map or a size other than the expected H×W is always rejected.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/tensor.h"

namespace mondi::teachers {

enum class TeacherMapPolicy { Reject, Mask };

struct TeacherMapReport {
  int64_t n_pixels = 0, n_valid = 0;  // n_valid: > 0 and finite after masking
  int64_t n_nan = 0, n_inf = 0, n_negative = 0;
  double min_depth = 0, max_depth = 0;  // over valid pixels
  std::string summary() const;          // one line, e.g. "307200 px, 99.8% valid, 0.41..7.9 m"
};

// map: [H][W] float32, modified in place under Mask. `what` names the file in messages.
TeacherMapReport check_teacher_map(Tensor& map, int H, int W, const std::string& what, TeacherMapPolicy policy);

// Reads a 16-bit .png/.pgm (/256) or .npy teacher map and checks it against H×W.
Tensor load_teacher_map(const std::string& path, int H, int W, TeacherMapPolicy policy,
                        TeacherMapReport* report = nullptr);

// Writes a teacher map as 16-bit PNG (value = floor(d·256), clamped to [0, 65535]).
void save_teacher_map(const std::string& path, const Tensor& depth_hw);

// Output names (relative paths) of the teacher maps of a list: each sparse-depth path relative to the
// deepest folder shared by all of them, with folders named "sparse_depth" dropped and the extension
// set to .png (VOID: <seq>/sparse_depth/<ts>.png -> <seq>/<ts>.png). Throws std::runtime_error when two
// entries map to the same name.
std::vector<std::string> teacher_output_names(const std::vector<std::string>& sparse_paths);

}  // namespace mondi::teachers
