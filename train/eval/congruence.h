#pragma once
// Positive congruence made measurable (paper §1, Yan et al. CVPR 2021), per image over the pixels the
// evaluation protocol counts (g > 0, min < g < max):
//   right_j(p)       = |d_j(p) − g(p)| ≤ tol·g(p)              (teacher j within a relative tolerance)
//   better_than_all  = #{p : e_student(p) < e_j(p) for every teacher j} / #counted
//   negative_flip_j  = #{p : right_j(p) and not right_student(p)} / #counted
// A student that learns none of its teachers' error modes has negative_flip_j = 0 for every j.
#include <cstdint>
#include <vector>

#include "engine/tensor.h"
#include "train/eval/metrics.h"

namespace mondi::eval {

struct Congruence {
  int64_t n_pixels = 0;
  double better_than_all = 0;
  double student_right = 0;             // fraction of pixels the student gets within tol
  std::vector<double> teacher_right;    // per teacher
  std::vector<double> negative_flip;    // per teacher
};

// student, teachers[j], gt: [H][W] metres.
Congruence congruence(const Tensor& student, const std::vector<Tensor>& teachers, const Tensor& gt, EvalRange range,
                      double tol = 0.05);
// Pixel-weighted combination of per-image results (all images must have the same teacher count).
Congruence combine(const std::vector<Congruence>& per_image);

}  // namespace mondi::eval
