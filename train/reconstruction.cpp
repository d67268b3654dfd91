#include "train/reconstruction.h"

#include "engine/ops_geometry.h"

namespace mondi::train {

Var reconstruct_temporal(const Var& depth, const Tensor& source_image, const Tensor& K, const Var& pose) {
  Var coords = reproject_coords(depth, K, pose);
  return grid_sample(constant(source_image), coords, kernels::Padding::Border);
}

Var reconstruct_stereo(const Var& depth, const Tensor& stereo_image, const Tensor& focal_baseline) {
  const int64_t N = focal_baseline.dim(0);
  const Tensor fb2 = focal_baseline.to(DType::F64);
  Tensor fb = Tensor::empty({N}, DType::F64);
  for (int64_t n = 0; n < N; ++n) fb.data<double>()[n] = fb2.data<double>()[2 * n] * fb2.data<double>()[2 * n + 1];
  Var coords = stereo_coords(depth, fb.to(depth.dtype()));
  return grid_sample(constant(stereo_image), coords, kernels::Padding::Border);
}

}  // namespace mondi::train
