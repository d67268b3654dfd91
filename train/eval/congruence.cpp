#include "train/eval/congruence.h"

#include <cmath>
#include <stdexcept>

namespace mondi::eval {

Congruence congruence(const Tensor& student, const std::vector<Tensor>& teachers, const Tensor& gt, EvalRange range,
                      double tol) {
  check_same_shape(student, gt, "congruence: student vs ground truth");
  for (auto& t : teachers) check_same_shape(t, gt, "congruence: teacher vs ground truth");
  const Tensor s = student.to(DType::F64), g = gt.to(DType::F64);
  std::vector<Tensor> tv;
  for (auto& t : teachers) tv.push_back(t.to(DType::F64));
  const size_t M = teachers.size();
  Congruence c;
  c.teacher_right.assign(M, 0);
  c.negative_flip.assign(M, 0);
  int64_t better = 0, srt = 0;
  std::vector<int64_t> right(M, 0), flips(M, 0);
  for (int64_t p = 0; p < g.numel(); ++p) {
    const double gv = g.data<double>()[p];
    if (!(gv > 0 && gv > range.min_depth && gv < range.max_depth)) continue;
    ++c.n_pixels;
    const double es = std::abs(s.data<double>()[p] - gv);
    const bool s_right = es <= tol * gv;
    srt += s_right;
    bool beats_all = true;
    for (size_t j = 0; j < M; ++j) {
      const double ej = std::abs(tv[j].data<double>()[p] - gv);
      beats_all = beats_all && es < ej;
      const bool t_right = ej <= tol * gv;
      right[j] += t_right;
      flips[j] += t_right && !s_right;
    }
    better += beats_all && M > 0;
  }
  if (c.n_pixels == 0) return c;
  const double n = double(c.n_pixels);
  c.better_than_all = double(better) / n;
  c.student_right = double(srt) / n;
  for (size_t j = 0; j < M; ++j) {
    c.teacher_right[j] = double(right[j]) / n;
    c.negative_flip[j] = double(flips[j]) / n;
  }
  return c;
}

Congruence combine(const std::vector<Congruence>& per_image) {
  Congruence c;
  if (per_image.empty()) return c;
  const size_t M = per_image[0].teacher_right.size();
  c.teacher_right.assign(M, 0);
  c.negative_flip.assign(M, 0);
  for (auto& x : per_image) {
    if (x.teacher_right.size() != M) throw std::invalid_argument("congruence: images differ in teacher count");
    const double n = double(x.n_pixels);
    c.n_pixels += x.n_pixels;
    c.better_than_all += x.better_than_all * n;
    c.student_right += x.student_right * n;
    for (size_t j = 0; j < M; ++j) {
      c.teacher_right[j] += x.teacher_right[j] * n;
      c.negative_flip[j] += x.negative_flip[j] * n;
    }
  }
  if (c.n_pixels == 0) return c;
  const double n = double(c.n_pixels);
  c.better_than_all /= n;
  c.student_right /= n;
  for (size_t j = 0; j < M; ++j) {
    c.teacher_right[j] /= n;
    c.negative_flip[j] /= n;
  }
  return c;
}

}  // namespace mondi::eval
