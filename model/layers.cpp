#include "model/layers.h"

#include <stdexcept>

#include "engine/ops.h"

namespace mondi::model {

void ParamBuilder::block(const std::string& label, const std::string& note) { blocks_.push_back({label, note, 0}); }

void ParamBuilder::count(int64_t n) {
  if (blocks_.empty()) block("(unlabelled)");
  blocks_.back().params += n;
}

Var ParamBuilder::conv_weight(const std::string& name, int k, int cin, int cout, int groups) {
  double fan_in = double(cin / groups) * k * k, fan_out = double(cout) * k * k;
  Init init = init_ == "kaiming_normal" ? Init::kaiming_normal(fan_in) : Init::xavier_normal(fan_in, fan_out);
  return param(name, {k, k, cin / groups, cout}, init);
}

Var ParamBuilder::param(const std::string& name, const Shape& shape, Init init) {
  count(shape_numel(shape));
  return ps_.create(name, shape, init);
}

Var ParamBuilder::buffer(const std::string& name, const Shape& shape, Init init) {
  return ps_.create_buffer(name, shape, init);
}

ConvActivation conv_activation(Activation a, double leaky_slope) {
  switch (a) {
    case Activation::LeakyReLU: return ConvActivation::leaky(leaky_slope);
    case Activation::ReLU: return ConvActivation::relu();
    case Activation::Linear: return {};
  }
  return {};
}

Var Conv::operator()(const Var& x) const { return (*this)(x, Activation::Linear, 0.0); }

Var Conv::operator()(const Var& x, Activation a, double slope) const {
  const ConvActivation act = conv_activation(a, slope);
  if (separable()) return depthwise_separable_conv2d(x, w, w_pw, stride, act);
  return conv2d(x, w, Conv2dArgs{stride, k / 2, 1, act});
}

Var Conv::upsampled(const Var& x, int64_t h, int64_t w, Activation a, double slope) const {
  if (!separable() && k == 3 && stride == 1 && h == 2 * x.dim(1) && w == 2 * x.dim(2))
    return conv2d_upsampled(x, this->w, conv_activation(a, slope));
  return (*this)(resize_nearest(x, h, w), a, slope);
}

Conv make_conv(ParamBuilder& b, const std::string& prefix, int k, int cin, int cout, int stride) {
  Conv c;
  c.k = k;
  c.stride = stride;
  c.w = b.conv_weight(prefix + ".conv.weight", k, cin, cout);
  return c;
}

Conv make_ds_conv(ParamBuilder& b, const std::string& prefix, int k, int cin, int cout, int stride) {
  Conv c;
  c.k = k;
  c.stride = stride;
  c.w = b.conv_weight(prefix + ".conv_depthwise.weight", k, cin, cin, cin);
  c.w_pw = b.conv_weight(prefix + ".conv_pointwise.weight", 1, cin, cout);
  return c;
}

Var VggBlock::operator()(const Var& x, Activation a, double slope) const {
  Var y = x;
  for (const Conv& c : convs) y = c(y, a, slope);
  return y;
}

VggBlock make_vgg(ParamBuilder& b, const std::string& prefix, int cin, int cout, int n_conv, int stride, bool ds) {
  if (n_conv < 1) throw std::invalid_argument("make_vgg: " + prefix + " needs at least one conv");
  VggBlock v;
  for (int i = 0; i < n_conv; ++i) {
    std::string name = prefix + ".conv_block." + std::to_string(i);
    int s = i == n_conv - 1 ? stride : 1;
    int ci = i == 0 ? cin : cout;
    v.convs.push_back(ds ? make_ds_conv(b, name, 3, ci, cout, s) : make_conv(b, name, 3, ci, cout, s));
  }
  return v;
}

}  // namespace mondi::model
