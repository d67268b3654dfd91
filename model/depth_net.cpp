#include "model/depth_net.h"

#include <stdexcept>

#include "engine/ops.h"

namespace mondi::model {

DepthNet::DepthNet(const DepthNetConfig& cfg, uint64_t seed, DType dtype)
    : cfg_(cfg), params_(std::make_unique<ParamStore>(dtype)) {
  cfg_.validate();
  ParamBuilder b(*params_, cfg_.initializer);
  s2d_ = SparseToDensePool(b, cfg_, "sparse_to_dense_pool");
  encoder_ = KBEncoder(b, cfg_, "encoder", 3, s2d_.out_channels());
  decoder_ = KBDecoder(b, cfg_, "decoder", encoder_.latent_channels(), encoder_.skip_channels());
  blocks_ = b.blocks();
  params_->finalize(seed);
}

Var DepthNet::forward_logits(const Var& image, const Var& sparse_depth, const Var& validity, const Tensor& K) const {
  if (image.value().rank() != 4 || image.dim(3) != 3)
    throw std::invalid_argument("DepthNet: image must be [N][H][W][3], got " + shape_str(image.shape()));
  check_shape(sparse_depth.value(), {image.dim(0), image.dim(1), image.dim(2), 1}, "DepthNet: sparse depth");
  check_shape(validity.value(), {image.dim(0), image.dim(1), image.dim(2), 1}, "DepthNet: validity map");
  check_dtype(image.value(), params_->dtype(), "DepthNet: image");
  check_dtype(sparse_depth.value(), params_->dtype(), "DepthNet: sparse depth");
  check_dtype(validity.value(), params_->dtype(), "DepthNet: validity map");
  Var f = s2d_.forward(sparse_depth, validity);
  EncoderOutput e = encoder_.forward(image, f, K);
  return decoder_.forward(e.latent, e.skips, image.dim(1), image.dim(2));
}

Var DepthNet::depth_from_logits(const Var& o) const {
  const double m = cfg_.min_depth, M = cfg_.max_depth;
  Var num = constant(Tensor::full({1, 1, 1, 1}, m, o.dtype()));
  return div(num, add_scalar(sigmoid(o), m / M));
}

Var DepthNet::forward(const Var& image, const Var& sparse_depth, const Var& validity, const Tensor& K) const {
  return depth_from_logits(forward_logits(image, sparse_depth, validity, K));
}

}  // namespace mondi::model
