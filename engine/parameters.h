#pragma once
// Named parameters whose values, gradients and Adam moments each live in one contiguous arena.
//
//   ParamStore ps;
//   Var w = ps.create("encoder.conv0.weight", {3, 3, 3, 48}, Init::xavier_normal(fan_in, fan_out));
//   ... declare every parameter ...
//   ps.finalize(seed);   // allocates the arenas, initialises values from Rng(seed, stream_id(name))
//
// Before finalize() the returned Vars have no storage. Each parameter's Var value/grad are views into
// the arenas, so the optimiser is one fused loop and a checkpoint is a few large writes.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "engine/autograd.h"

namespace mondi {

struct Init {
  enum class Kind { Zeros, Ones, Constant, Normal, Uniform } kind = Kind::Zeros;
  double a = 0, b = 0;  // Normal: mean a, std b. Uniform: [a, b). Constant: a.
  static Init zeros() { return {Kind::Zeros}; }
  static Init ones() { return {Kind::Ones}; }
  static Init constant(double v) { return {Kind::Constant, v}; }
  static Init normal(double mean, double std) { return {Kind::Normal, mean, std}; }
  // Xavier/Glorot normal: std = gain·sqrt(2 / (fan_in + fan_out)).
  static Init xavier_normal(double fan_in, double fan_out, double gain = 1.0);
  // Kaiming/He normal (fan-in mode): std = gain / sqrt(fan_in), gain = sqrt(2) for ReLU.
  static Init kaiming_normal(double fan_in, double gain = 1.4142135623730951);
  static Init kaiming_uniform(double fan_in, double gain = 1.4142135623730951);
};

struct ParamInfo {
  std::string name;
  Shape shape;
  Init init;
  int group = 0;       // optimiser group (per-group learning rates)
  int64_t offset = 0;  // element offset into the arenas
  int64_t numel = 0;
  Var var;
  bool trainable = true;
};

class ParamStore {
 public:
  explicit ParamStore(DType dtype = DType::F32) : dtype_(dtype) {}
  ParamStore(const ParamStore&) = delete;
  ParamStore& operator=(const ParamStore&) = delete;

  // Names must be unique. `group` selects the optimiser group.
  Var create(const std::string& name, const Shape& shape, Init init, int group = 0);
  // A non-trainable buffer (e.g. batch-norm running statistics): stored and checkpointed, no grad.
  Var create_buffer(const std::string& name, const Shape& shape, Init init);
  void finalize(uint64_t seed);
  bool finalized() const { return finalized_; }

  DType dtype() const { return dtype_; }
  int64_t numel() const { return total_; }  // all elements, buffers included
  int64_t trainable_numel() const;
  const std::vector<ParamInfo>& params() const { return params_; }
  const ParamInfo& info(const std::string& name) const;
  Var get(const std::string& name) const { return info(name).var; }
  bool contains(const std::string& name) const { return index_.count(name) > 0; }

  Tensor& values() { return values_; }  // flat [numel]
  Tensor& grads() { return grads_; }    // flat [numel]; buffers' slots stay zero
  const Tensor& values() const { return values_; }
  void zero_grad();

 private:
  DType dtype_;
  std::vector<ParamInfo> params_;
  std::map<std::string, std::size_t> index_;
  int64_t total_ = 0;
  bool finalized_ = false;
  Tensor values_, grads_;
};

}  // namespace mondi
