#include "model/kb_encoder.h"

#include <stdexcept>

#include "engine/ops.h"

namespace mondi::model {

KBEncoder::KBEncoder(ParamBuilder& b, const DepthNetConfig& cfg, const std::string& prefix, int image_channels,
                     int depth_channels)
    : act_(cfg.activation), slope_(cfg.leaky_slope), intrinsics_bug_(cfg.reference_intrinsics_bug) {
  cfg.validate();
  int c_img = image_channels, c_dep = depth_channels, c_fused = 0;
  has_conv0_ = cfg.uses_backprojection(1);
  if (has_conv0_) {
    b.block(prefix + ".conv0_image");
    conv0_image_ = make_conv(b, prefix + ".conv0_image", 3, c_img, cfg.image_filters[0], 1);
    b.block(prefix + ".conv0_depth");
    conv0_depth_ = make_conv(b, prefix + ".conv0_depth", 3, c_dep, cfg.depth_filters[0], 1);
    c_img = cfg.image_filters[0];
    c_dep = cfg.depth_filters[0];
  }
  for (int l = 1; l <= 5; ++l) {
    const int i = l - 1, n_conv = cfg.convs_per_level[i];
    const bool ds = cfg.uses_depthwise_separable(l);
    Level L;
    L.kb = cfg.uses_backprojection(l);
    if (L.kb) {
      L.image_used = l < 5 && cfg.uses_backprojection(l + 1);
      const std::string p = prefix + ".calibrated_backprojection" + std::to_string(l);
      b.block(p + ".conv_image", L.image_used ? "" : "dead: output never consumed");
      L.image = make_vgg(b, p + ".conv_image", c_img, cfg.image_filters[i], n_conv, 2, ds);
      b.block(p + ".conv_depth");
      L.depth = make_vgg(b, p + ".conv_depth", c_dep + 3, cfg.depth_filters[i], n_conv, 2, ds);
      b.block(p + ".proj_depth");
      L.z = make_conv(b, p + ".proj_depth", 1, c_dep, 1, 1);
      b.block(p + ".conv_fused");
      L.fused = make_conv(b, p + ".conv_fused", 1, c_img + 3 + c_fused, cfg.fused_filters[i], 2);
      c_img = cfg.image_filters[i];
      c_fused = cfg.fused_filters[i];
      skip_channels_.push_back(c_fused + cfg.depth_filters[i]);
    } else {
      const std::string p = prefix + ".conv" + std::to_string(l);
      b.block(p + "_image");
      L.image = make_vgg(b, p + "_image", c_fused ? c_fused : c_img, cfg.image_filters[i], n_conv, 2, ds);
      b.block(p + "_depth");
      L.depth = make_vgg(b, p + "_depth", c_dep, cfg.depth_filters[i], n_conv, 2, ds);
      c_img = cfg.image_filters[i];
      c_fused = 0;
      skip_channels_.push_back(c_img + cfg.depth_filters[i]);
    }
    c_dep = cfg.depth_filters[i];
    levels_.push_back(std::move(L));
  }
  latent_channels_ = skip_channels_.back();
  skip_channels_.pop_back();
}

EncoderOutput KBEncoder::forward(const Var& image, const Var& depth, const Tensor& K) const {
  if (image.value().rank() != 4 || depth.value().rank() != 4 || image.dim(0) != depth.dim(0) ||
      image.dim(1) != depth.dim(1) || image.dim(2) != depth.dim(2))
    throw std::invalid_argument("KBEncoder: image " + shape_str(image.shape()) + " and depth features " +
                                shape_str(depth.shape()) + " must be [N][H][W][C] of one size");
  check_shape(K, {image.dim(0), 3, 3}, "KBEncoder: intrinsics");
  const int64_t H = image.dim(1), W = image.dim(2);
  const int64_t H1 = (H + 1) / 2, W1 = (W + 1) / 2;
  const DType dt = image.dtype();
  const Tensor K_dt = K.to(dt);
  Var I = image, D = depth, F;
  if (has_conv0_) {
    I = conv0_image_(image, act_, slope_);
    D = conv0_depth_(depth, act_, slope_);
  }
  EncoderOutput out;
  for (std::size_t i = 0; i < levels_.size(); ++i) {
    const Level& L = levels_[i];
    Var skip;
    if (L.kb) {
      const int64_t h = I.dim(1), w = I.dim(2);
      const Tensor K_l = intrinsics_for_level(K_dt, int(i), int(H), int(W), int(h), int(w), int(H1), int(W1),
                                              intrinsics_bug_);
      Var X = constant(camera_coords(K_l, int(K.dim(0)), int(h), int(w)));
      Var Dn = L.depth(concat({D, X}, -1), act_, slope_);
      Var z = L.z(D, act_, slope_);
      Var xyz = mul(X, z);
      Var Fn = L.fused(F.defined() ? concat({I, xyz, F}, -1) : concat({I, xyz}, -1), act_, slope_);
      Var In = L.image_used ? L.image(I, act_, slope_) : Var();
      skip = concat({Fn, Dn}, -1);
      I = In;
      D = Dn;
      F = Fn;
    } else {
      Var In = L.image(F.defined() ? F : I, act_, slope_);
      Var Dn = L.depth(D, act_, slope_);
      skip = concat({In, Dn}, -1);
      I = In;
      D = Dn;
      F = Var();
    }
    if (i + 1 < levels_.size()) out.skips.push_back(skip);
    else out.latent = skip;
  }
  return out;
}

}  // namespace mondi::model
