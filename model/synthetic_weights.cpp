#include "model/synthetic_weights.h"

#include <cmath>
#include <stdexcept>

namespace mondi::model {

uint64_t fnv1a64(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

uint64_t splitmix64(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

void fill_synthetic_weights(ParamStore& ps, uint64_t seed) {
  for (const ParamInfo& p : ps.params()) {
    if (!p.trainable) continue;
    const uint64_t h = fnv1a64(p.name) ^ seed;
    auto q = [&](int64_t i) { return double(int64_t((splitmix64(h + uint64_t(i) * 0x9E3779B97F4A7C15ull) >> 11) % 257) - 128); };
    double scale = 0, offset = 0;
    if (ends_with(p.name, ".batch_norm.weight")) {
      scale = 1.0 / 1024, offset = 1;
    } else if (ends_with(p.name, ".batch_norm.bias")) {
      scale = 1.0 / 1024;
    } else {
      if (p.shape.size() != 4) throw std::invalid_argument("fill_synthetic_weights: '" + p.name + "' is not a conv weight");
      const double k2 = double(p.shape[0] * p.shape[1]);
      const double sigma = std::sqrt(2.0 / (double(p.shape[2]) * k2));
      scale = std::ldexp(1.0, int(std::floor(std::log2(sigma * std::sqrt(3.0)) + 0.5))) / 128;
    }
    Tensor& v = p.var.impl()->value;
    for (int64_t i = 0; i < p.numel; ++i) {
      const double w = offset + q(i) * scale;
      if (v.dtype() == DType::F32) v.data<float>()[i] = float(w);
      else v.data<double>()[i] = w;
    }
  }
}

}  // namespace mondi::model
