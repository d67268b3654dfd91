#pragma once
// Classical depth-completion teachers: functions (sparse depth, RGB image, K) -> dense depth.
//   sparse: [H][W] float32, metres, 0 = no measurement (must be finite and >= 0, at least one > 0)
//   image:  [H][W][3] float32, 0..255 (may be undefined for methods that ignore the image)
//   K:      [3][3] intrinsics (may be undefined; no classical teacher here needs it)
// Every teacher returns a [H][W] float32 depth map in metres and is deterministic (bitwise identical
// for any OMP_NUM_THREADS). Registered names: see teacher_names().
#include <functional>
#include <string>
#include <vector>

#include "engine/tensor.h"

namespace mondi::teachers {

using TeacherFn = std::function<Tensor(const Tensor& sparse, const Tensor& image, const Tensor& K)>;

struct TeacherInfo {
  std::string name, summary;
  bool needs_image = false;
  TeacherFn run;
};

// Built-in teachers in a fixed order: nearest, ip_basic, ip_basic_vio, edge_aware, harmonic.
const std::vector<TeacherInfo>& teacher_registry();
std::vector<std::string> teacher_names();
// Throws std::invalid_argument listing the known names when `name` is unknown.
const TeacherInfo& find_teacher(const std::string& name);

// Validates the inputs shared by all teachers; `what` names the caller in the message.
// Rejects: rank/shape errors, NaN/inf/negative sparse depth, an empty sparse map, an image whose
// size differs from the sparse map or with values outside [0, 255], K that is not 3x3.
void check_teacher_inputs(const Tensor& sparse, const Tensor& image, const Tensor& K, const char* what,
                          bool needs_image);

// Number of pixels with sparse depth > 0.
int64_t count_sparse_points(const Tensor& sparse);

}  // namespace mondi::teachers
