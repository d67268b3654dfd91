#pragma once
// Deterministic "synthetic" weights that an independent implementation (tools/torch_models.py) can
// reproduce bit for bit without sharing a file or an RNG (PyTorch parity fixtures, benchmarks):
//   h    = FNV-1a-64(name) XOR seed
//   x_i  = splitmix64(h + i·0x9E3779B97F4A7C15)       (i = element index in HWIO order, uint64 wrap)
//   q_i  = ((x_i >> 11) mod 257) − 128                 (integer in [−128, 128])
//   conv weight [k][k][cg][co]:  w_i = q_i/128 · 2^e,  e = ⌊log2(σ·√3) + 0.5⌋,  σ = sqrt(2/(cg·k²))
//     (uniform with roughly the He/Kaiming standard deviation, so activations keep their scale through
//     the depth and the output varies with the input; every value is exact in float32)
//   batch-norm weight γ_i = 1 + q_i/1024, bias β_i = q_i/1024; buffers keep their initial values.
#include <cstdint>
#include <string>

#include "engine/parameters.h"

namespace mondi::model {

uint64_t fnv1a64(const std::string& s);
uint64_t splitmix64(uint64_t z);
// Overwrites every trainable parameter of `ps` as above (names ending in ".batch_norm.weight"/".bias"
// use the γ/β rules, all other parameters must be rank-4 conv weights).
void fill_synthetic_weights(ParamStore& ps, uint64_t seed);

}  // namespace mondi::model
