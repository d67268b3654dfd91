#include "engine/parameters.h"

#include <cmath>
#include <stdexcept>

#include "engine/rng.h"

namespace mondi {

Init Init::xavier_normal(double fan_in, double fan_out, double gain) {
  return normal(0.0, gain * std::sqrt(2.0 / (fan_in + fan_out)));
}
Init Init::kaiming_normal(double fan_in, double gain) { return normal(0.0, gain / std::sqrt(fan_in)); }
Init Init::kaiming_uniform(double fan_in, double gain) {
  double bound = gain * std::sqrt(3.0 / fan_in);
  return {Kind::Uniform, -bound, bound};
}

Var ParamStore::create(const std::string& name, const Shape& shape, Init init, int group) {
  if (finalized_) throw std::logic_error("ParamStore::create(" + name + ") after finalize()");
  if (index_.count(name)) throw std::invalid_argument("ParamStore: duplicate parameter name '" + name + "'");
  ParamInfo p;
  p.name = name;
  p.shape = shape;
  p.init = init;
  p.group = group;
  p.offset = total_;
  p.numel = shape_numel(shape);
  p.var = Var(Tensor(), true, name);
  total_ += p.numel;
  index_[name] = params_.size();
  params_.push_back(std::move(p));
  return params_.back().var;
}

Var ParamStore::create_buffer(const std::string& name, const Shape& shape, Init init) {
  Var v = create(name, shape, init, -1);
  params_.back().trainable = false;
  v.impl()->requires_grad = false;
  return v;
}

int64_t ParamStore::trainable_numel() const {
  int64_t n = 0;
  for (auto& p : params_) n += p.trainable ? p.numel : 0;
  return n;
}

const ParamInfo& ParamStore::info(const std::string& name) const {
  auto it = index_.find(name);
  if (it == index_.end()) throw std::invalid_argument("ParamStore: no parameter named '" + name + "'");
  return params_[it->second];
}

void ParamStore::finalize(uint64_t seed) {
  if (finalized_) throw std::logic_error("ParamStore::finalize() called twice");
  values_ = Tensor::zeros({std::max<int64_t>(total_, 1)}, dtype_);
  grads_ = Tensor::zeros({std::max<int64_t>(total_, 1)}, dtype_);
  // Every parameter's value and gradient are views of the arenas.
  for (auto& p : params_) {
    VarImpl* impl = p.var.impl();
    impl->value = values_.slice_view(p.offset, p.shape);
    if (p.trainable) impl->grad = grads_.slice_view(p.offset, p.shape);
    Rng rng(seed, stream_id(p.name.c_str()));
    for (int64_t i = 0; i < p.numel; ++i) {
      double x = 0;
      switch (p.init.kind) {
        case Init::Kind::Zeros: x = 0; break;
        case Init::Kind::Ones: x = 1; break;
        case Init::Kind::Constant: x = p.init.a; break;
        case Init::Kind::Normal: x = p.init.a + p.init.b * rng.normal(uint64_t(i)); break;
        case Init::Kind::Uniform: x = rng.uniform(uint64_t(i), p.init.a, p.init.b); break;
      }
      if (dtype_ == DType::F32) impl->value.data<float>()[i] = float(x);
      else impl->value.data<double>()[i] = x;
    }
  }
  finalized_ = true;
}

void ParamStore::zero_grad() {
  if (grads_.defined()) grads_.zero();
}

}  // namespace mondi
