#include "engine/adam.h"

#include <cmath>
#include <stdexcept>

namespace mondi {

Adam::Adam(ParamStore& ps, AdamConfig cfg) : ps_(ps), cfg_(cfg) {
  if (!ps.finalized()) throw std::logic_error("Adam: ParamStore must be finalized first");
  int groups = 1;
  for (auto& p : ps.params()) groups = std::max(groups, p.group + 1);
  lr_.assign(groups, 1e-3);
  // Adjacent trainable parameters of one group form one range: one fused loop per range.
  for (auto& p : ps.params()) {
    if (!p.trainable) continue;
    if (!ranges_.empty() && ranges_.back().group == p.group && ranges_.back().offset + ranges_.back().numel == p.offset)
      ranges_.back().numel += p.numel;
    else
      ranges_.push_back({p.offset, p.numel, p.group});
  }
  m_ = Tensor::zeros(ps.values().shape(), ps.dtype());
  v_ = Tensor::zeros(ps.values().shape(), ps.dtype());
}

void Adam::set_lr(double lr) {
  for (auto& x : lr_) x = lr;
}
void Adam::set_group_lr(int g, double lr) {
  if (g < 0 || g >= int(lr_.size())) throw std::out_of_range("Adam: no parameter group " + std::to_string(g));
  lr_[g] = lr;
}
double Adam::lr(int g) const { return lr_.at(g); }

namespace {
template <class T>
void adam_update(T* theta, const T* grad, T* m, T* v, int64_t n, double lr, const AdamConfig& c, int64_t t) {
  const T b1 = T(c.beta1), b2 = T(c.beta2), wd = T(c.weight_decay), eps = T(c.eps);
  const double bc1 = 1.0 - std::pow(c.beta1, double(t)), bc2 = 1.0 - std::pow(c.beta2, double(t));
  const T step = T(lr / bc1), sqrt_bc2 = T(std::sqrt(bc2));
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    T g = grad[i] + wd * theta[i];
    m[i] = b1 * m[i] + (T(1) - b1) * g;
    v[i] = b2 * v[i] + (T(1) - b2) * g * g;
    theta[i] -= step * m[i] / (std::sqrt(v[i]) / sqrt_bc2 + eps);
  }
}
}  // namespace

void Adam::step() {
  ++t_;
  for (const Range& r : ranges_) {
    double lr = lr_[r.group];
    if (ps_.dtype() == DType::F32)
      adam_update(ps_.values().data<float>() + r.offset, ps_.grads().data<float>() + r.offset,
                  m_.data<float>() + r.offset, v_.data<float>() + r.offset, r.numel, lr, cfg_, t_);
    else
      adam_update(ps_.values().data<double>() + r.offset, ps_.grads().data<double>() + r.offset,
                  m_.data<double>() + r.offset, v_.data<double>() + r.offset, r.numel, lr, cfg_, t_);
  }
}

}  // namespace mondi
