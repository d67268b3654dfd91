#pragma once
// Adam (Kingma & Ba) with PyTorch's update order, fused over the parameter arena:
//   g ← ∇ + wd·θ;  m ← β1 m + (1−β1) g;  v ← β2 v + (1−β2) g²
//   θ ← θ − (lr / (1−β1ᵗ)) · m / (sqrt(v) / sqrt(1−β2ᵗ) + ε)
// One learning rate per parameter group; t counts optimiser steps (starting at 1).
#include <cstdint>
#include <vector>

#include "engine/parameters.h"

namespace mondi {

struct AdamConfig {
  double beta1 = 0.9, beta2 = 0.999, eps = 1e-8, weight_decay = 0.0;
};

class Adam {
 public:
  Adam(ParamStore& params, AdamConfig cfg = {});
  void set_lr(double lr);                 // every group
  void set_group_lr(int group, double lr);
  double lr(int group = 0) const;
  void step();  // one update from the current gradients (does not zero them)
  int64_t steps() const { return t_; }

  // State for checkpoints.
  Tensor& m() { return m_; }
  Tensor& v() { return v_; }
  void set_steps(int64_t t) { t_ = t; }
  const AdamConfig& config() const { return cfg_; }

 private:
  ParamStore& ps_;
  AdamConfig cfg_;
  struct Range {
    int64_t offset, numel;
    int group;
  };
  std::vector<Range> ranges_;
  std::vector<double> lr_;
  Tensor m_, v_;
  int64_t t_ = 0;
};

}  // namespace mondi
