#include "train/pose_error.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace mondi::train {

PoseError pose_error(const Tensor& T_hat, const Tensor& T) {
  if (T_hat.numel() != 16 || T.numel() != 16) {
    std::string msg = "pose_error: poses must be 4x4, got ";
    msg += shape_str(T_hat.shape());
    msg += " and ";
    msg += shape_str(T.shape());
    throw std::invalid_argument(msg);
  }
  const Tensor a = T_hat.to(DType::F64), b = T.to(DType::F64);
  const double *p = a.data<double>(), *q = b.data<double>();
  PoseError e;
  double d2 = 0, h2 = 0, t2 = 0, trace = 0;
  for (int i = 0; i < 3; ++i) {
    const double th = p[4 * i + 3], t = q[4 * i + 3];
    d2 += (th - t) * (th - t), h2 += th * th, t2 += t * t;
    for (int j = 0; j < 3; ++j) trace += p[4 * i + j] * q[4 * i + j];  // tr(R̂ᵀR) = Σ R̂_ij R_ij
  }
  e.t_err = std::sqrt(d2), e.t_norm_hat = std::sqrt(h2), e.t_norm = std::sqrt(t2);
  e.r_err_deg = std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  return e;
}

}  // namespace mondi::train
