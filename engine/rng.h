#pragma once
// Counter-based random numbers (Philox4x32-10, Salmon et al., SC 2011). A draw is a pure function
// of (seed, stream, index): no hidden state, so any split of the work over threads, any order of
// evaluation and any resume point gives the same numbers. Use one `stream` per purpose (weight
// init of parameter k, crop of epoch e, ...) and `index` for the element within it.
#include <array>
#include <cmath>
#include <cstdint>

namespace mondi {

inline std::array<uint32_t, 4> philox4x32(std::array<uint32_t, 4> ctr, std::array<uint32_t, 2> key) {
  constexpr uint32_t M0 = 0xD2511F53u, M1 = 0xCD9E8D57u, W0 = 0x9E3779B9u, W1 = 0xBB67AE85u;
  for (int r = 0; r < 10; ++r) {
    uint64_t p0 = uint64_t(M0) * ctr[0], p1 = uint64_t(M1) * ctr[2];
    ctr = {uint32_t(p1 >> 32) ^ ctr[1] ^ key[0], uint32_t(p1), uint32_t(p0 >> 32) ^ ctr[3] ^ key[1], uint32_t(p0)};
    key[0] += W0;
    key[1] += W1;
  }
  return ctr;
}

// Mixes a string-free purpose tag into a stream id: stream_id("crop", epoch).
constexpr uint64_t stream_id(const char* tag, uint64_t sub = 0) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (const char* c = tag; *c; ++c) h = (h ^ uint8_t(*c)) * 1099511628211ull;
  return h ^ (sub * 0x9E3779B97F4A7C15ull);
}

class Rng {
 public:
  Rng(uint64_t seed, uint64_t stream) : seed_(seed), stream_(stream) {}
  uint64_t seed() const { return seed_; }
  uint64_t stream() const { return stream_; }
  // Four independent 32-bit words for counter `index`.
  std::array<uint32_t, 4> bits(uint64_t index) const {
    return philox4x32({uint32_t(index), uint32_t(index >> 32), uint32_t(stream_), uint32_t(stream_ >> 32)},
                      {uint32_t(seed_), uint32_t(seed_ >> 32)});
  }
  uint32_t u32(uint64_t index) const { return bits(index)[0]; }
  // Uniform in [0, 1) with 53 random bits.
  double uniform(uint64_t index) const {
    auto b = bits(index);
    uint64_t x = (uint64_t(b[0]) << 21) ^ (uint64_t(b[1]) >> 11);
    return double(x & ((1ull << 53) - 1)) * (1.0 / 9007199254740992.0);
  }
  double uniform(uint64_t index, double lo, double hi) const { return lo + (hi - lo) * uniform(index); }
  // Uniform integer in [0, n), n > 0 (64-bit multiply-shift; bias < 2^-32 for n < 2^32).
  uint64_t below(uint64_t index, uint64_t n) const {
    auto b = bits(index);
    uint64_t x = (uint64_t(b[2]) << 32) | b[3];
    return uint64_t((__uint128_t(x) * n) >> 64);
  }
  // Standard normal (Box-Muller on the counter's words).
  double normal(uint64_t index) const {
    auto b = bits(index);
    double u1 = (double(b[0]) + 1.0) * (1.0 / 4294967297.0);  // (0, 1]
    double u2 = double(b[1]) * (1.0 / 4294967296.0);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t seed_, stream_;
};

}  // namespace mondi
