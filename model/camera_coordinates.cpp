#include "model/camera_coordinates.h"

#include <cmath>
#include <stdexcept>

namespace mondi::model {

Tensor camera_coordinates(const Tensor& K, int64_t h, int64_t w, double sx, double sy, DType dt) {
  if (K.rank() != 3 || K.dim(1) != 3 || K.dim(2) != 3)
    throw std::invalid_argument("camera_coordinates: intrinsics must be [N][3][3], got " + shape_str(K.shape()));
  const int64_t N = K.dim(0);
  std::vector<double> k = K.to_vector();
  const float fsx = float(sx), fsy = float(sy);
  const float scale[9] = {fsx, 1.f, fsx, 1.f, fsy, fsy, 1.f, 1.f, 1.f};
  Tensor X = Tensor::empty({N, h, w, 3}, dt);
  for (int64_t n = 0; n < N; ++n) {
    double a[9];
    for (int i = 0; i < 9; ++i) a[i] = double(float(k[n * 9 + i]) * scale[i]);
    double c00 = a[4] * a[8] - a[5] * a[7], c01 = a[5] * a[6] - a[3] * a[8], c02 = a[3] * a[7] - a[4] * a[6];
    double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
    if (!(std::abs(det) > 1e-300) || !std::isfinite(det))
      throw std::invalid_argument("camera_coordinates: intrinsics of sample " + std::to_string(n) + " are singular");
    double inv[9] = {c00 / det, (a[2] * a[7] - a[1] * a[8]) / det, (a[1] * a[5] - a[2] * a[4]) / det,
                     c01 / det, (a[0] * a[8] - a[2] * a[6]) / det, (a[2] * a[3] - a[0] * a[5]) / det,
                     c02 / det, (a[1] * a[6] - a[0] * a[7]) / det, (a[0] * a[4] - a[1] * a[3]) / det};
    for (int64_t v = 0; v < h; ++v)
      for (int64_t u = 0; u < w; ++u) {
        int64_t o = ((n * h + v) * w + u) * 3;
        for (int r = 0; r < 3; ++r) {
          double x = inv[r * 3 + 0] * double(u) + inv[r * 3 + 1] * double(v) + inv[r * 3 + 2];
          if (dt == DType::F32) X.data<float>()[o + r] = float(x);
          else X.data<double>()[o + r] = x;
        }
      }
  }
  return X;
}

}  // namespace mondi::model
