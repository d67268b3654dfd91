// Convolution kernels: fast (implicit GEMM, tap columns, Winograd, depthwise) against the plain references,
// exact small-integer cases, thread-count determinism, and float64 central-difference gradient checks of
// the references.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/rng.h"
#include "kernels/conv2d.h"
#include "kernels/conv2d_pointwise.h"
#include "kernels/conv2d_tap_columns.h"
#include "kernels/conv2d_winograd.h"
#include "tests/cases/conv_cases.h"
#include "kernels/depthwise.h"
#include "kernels/gemm.h"
#include "kernels/gemm_microkernel.h"

using namespace mondi;
using namespace mondi::kernels;

namespace {

ConvGeom geom(int N, int H, int W, int Cin, int Cout, int K, int s, int p, int groups, int KW = 0) {
  ConvGeom g;
  g.N = N, g.H = H, g.W = W, g.Cin = Cin, g.Cout = Cout, g.KH = K, g.KW = KW ? KW : K;
  g.stride = s, g.pad = p, g.groups = groups;
  return g;
}

const std::vector<ConvGeom>& shapes() {
  static const std::vector<ConvGeom> v = [] {
    std::vector<ConvGeom> g;
    for (const cases::ConvCase& c : cases::conv_cases(cases::kKernelTest)) g.push_back(cases::geom_of(c));
    return g;
  }();
  return v;
}

template <class T>
std::vector<T> random_vec(size_t n, uint64_t stream, bool small_int) {
  Rng r(11, stream);
  std::vector<T> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = small_int ? T(int(r.below(i, 5)) - 2) : T(r.uniform(i, -1, 1));
  return v;
}

std::vector<double> to_d(const std::vector<float>& v) { return {v.begin(), v.end()}; }

// Counts elements of `fast` that differ from `ref` (exactly, or by more than tol·(1 + |ref|)); NaN counts.
int mismatches(const std::vector<float>& fast, const std::vector<double>& ref, bool exact, double tol) {
  int bad = 0;
  for (size_t i = 0; i < fast.size(); ++i)
    if (exact ? double(fast[i]) != ref[i] : !(std::abs(fast[i] - ref[i]) <= tol * (1 + std::abs(ref[i])))) ++bad;
  return bad;
}

// The three passes of one convolution path; an empty function is a pass the path does not have.
struct ConvPath {
  std::function<void(const ConvGeom&, const float*, const float*, float*)> forward, weights;
  std::function<void(const ConvGeom&, const float*, const float*, float*, bool)> data;  // last: accumulate
};

ConvPath dispatched() {
  return {[](const ConvGeom& g, const float* x, const float* w, float* y) { conv2d_forward(g, x, w, y); },
          conv2d_backward_weights, conv2d_backward_data};
}

void compare_fast_ref(const ConvGeom& g, bool small_int, uint64_t seed, const ConvPath& path = dispatched()) {
  INFO(g.str() << std::string(small_int ? " small-int" : " random"));
  const double tol = 2e-6 * g.KH * g.KW * g.cin_g() + 1e-6;
  auto x = random_vec<float>(g.x_size(), seed, small_int), w = random_vec<float>(g.w_size(), seed + 1, small_int);
  auto dy = random_vec<float>(g.y_size(), seed + 2, small_int);
  if (path.forward) {
    std::vector<float> y(g.y_size(), 1e30f);
    path.forward(g, x.data(), w.data(), y.data());
    std::vector<double> yr(g.y_size());
    conv2d_forward_ref<double>(g, to_d(x).data(), to_d(w).data(), yr.data());
    CHECK(mismatches(y, yr, small_int, tol) == 0);
  }
  if (path.data) {
    const double tol_dx = 2e-6 * g.KH * g.KW * g.cout_g() + 1e-6;
    auto dx = random_vec<float>(g.x_size(), seed + 3, small_int);  // backward adds into existing values
    auto dxr = to_d(dx);
    path.data(g, dy.data(), w.data(), dx.data(), true);
    conv2d_backward_data_ref<double>(g, to_d(dy).data(), to_d(w).data(), dxr.data());
    CHECK(mismatches(dx, dxr, small_int, tol_dx) == 0);
    // accumulate = false: every element is overwritten, whatever the buffer held.
    std::vector<float> fresh(g.x_size(), std::nanf(""));
    std::vector<double> fresh_r(g.x_size(), 0.0);
    path.data(g, dy.data(), w.data(), fresh.data(), false);
    conv2d_backward_data_ref<double>(g, to_d(dy).data(), to_d(w).data(), fresh_r.data());
    CHECK(mismatches(fresh, fresh_r, small_int, tol_dx) == 0);
  }
  if (path.weights) {
    auto dw = random_vec<float>(g.w_size(), seed + 4, small_int);
    auto dwr = to_d(dw);
    path.weights(g, x.data(), dy.data(), dw.data());
    conv2d_backward_weights_ref<double>(g, to_d(x).data(), to_d(dy).data(), dwr.data());
    CHECK(mismatches(dw, dwr, small_int, 2e-6 * g.N * g.Ho() * g.Wo() + 1e-6) == 0);
  }
}

// The three passes on 1 and on 2 threads give the same bits.
void check_thread_independence(const ConvGeom& g, const ConvPath& path) {
  INFO(g.str());
  auto x = random_vec<float>(g.x_size(), 1, false), w = random_vec<float>(g.w_size(), 2, false);
  auto dy = random_vec<float>(g.y_size(), 3, false);
  const int saved = omp_get_max_threads();
  std::vector<float> out[2][3];
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    out[t][0].assign(g.y_size(), 0.f);
    out[t][1].assign(g.x_size(), 0.5f);
    out[t][2].assign(g.w_size(), 0.25f);
    path.forward(g, x.data(), w.data(), out[t][0].data());
    path.data(g, dy.data(), w.data(), out[t][1].data(), true);
    path.weights(g, x.data(), dy.data(), out[t][2].data());
  }
  omp_set_num_threads(saved);
  for (int k = 0; k < 3; ++k)
    CHECK(std::memcmp(out[0][k].data(), out[1][k].data(), out[0][k].size() * sizeof(float)) == 0);
}

}  // namespace

TEST_CASE("conv2d fast kernels match the reference on random shapes") {
  uint64_t seed = 1;
  for (const ConvGeom& g : shapes()) compare_fast_ref(g, false, seed += 10);
}

TEST_CASE("conv2d fast kernels are exact on small integers") {
  uint64_t seed = 1000;
  for (const ConvGeom& g : shapes()) compare_fast_ref(g, true, seed += 10);
  // A hand-checked 1-channel 3x3 case: all-ones weights sum each 3x3 neighbourhood (zero padded).
  ConvGeom g = geom(1, 3, 3, 1, 1, 3, 1, 1, 1);
  const float x[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9}, w[9] = {1, 1, 1, 1, 1, 1, 1, 1, 1};
  float y[9];
  conv2d_forward(g, x, w, y);
  const float expect[9] = {12, 21, 16, 27, 45, 33, 24, 39, 28};
  for (int i = 0; i < 9; ++i) CHECK(y[i] == expect[i]);
}

// The dispatch sends only large enough convolutions to Winograd, so the specialised paths are also called
// directly, on every kernel-test shape they accept.
TEST_CASE("Winograd F(2x2, 3x3) passes match the reference, exactly on small integers, for any thread count") {
  const ConvPath wino{[](const ConvGeom& g, const float* x, const float* w,
                         float* y) { detail::conv2d_forward_winograd(g, x, w, y, {}); },
                      detail::conv2d_backward_weights_winograd, detail::conv2d_backward_data_winograd};
  uint64_t seed = 7000;
  int n = 0;
  for (const ConvGeom& g : shapes())
    if (g.KH == 3 && detail::winograd_accepts(g)) {
      compare_fast_ref(g, false, seed += 10, wino);
      compare_fast_ref(g, true, seed += 10, wino);
      ++n;
    }
  CHECK(n >= 8);
  // Chunked weight-gradient reduction (several tile runs per chunk) and the thread count.
  const ConvGeom g = geom(2, 37, 41, 33, 40, 3, 1, 1, 1);
  compare_fast_ref(g, false, 11, wino);
  check_thread_independence(g, wino);
}

// The 2×2 kernels of conv2d_upsampled's output phases (padding 1, an (h+1)×(w+1) output), and padding 0.
TEST_CASE("Winograd F(2x2, 2x2) passes match the reference, exactly on small integers, for any thread count") {
  const ConvPath wino{[](const ConvGeom& g, const float* x, const float* w,
                         float* y) { detail::conv2d_forward_winograd(g, x, w, y, {}); },
                      detail::conv2d_backward_weights_winograd, detail::conv2d_backward_data_winograd};
  const ConvGeom cases[] = {geom(1, 1, 1, 1, 1, 2, 1, 1, 1),   geom(1, 5, 4, 3, 2, 2, 1, 1, 1),
                            geom(2, 7, 9, 17, 5, 2, 1, 1, 1),  geom(1, 6, 11, 16, 33, 2, 1, 0, 1),
                            geom(1, 14, 18, 40, 48, 2, 1, 1, 1), geom(3, 9, 8, 33, 31, 2, 1, 0, 1)};
  std::vector<ConvGeom> all(std::begin(cases), std::end(cases));
  for (const ConvGeom& g : shapes())
    if (g.KH == 2 && detail::winograd_accepts(g)) all.push_back(g);
  CHECK(all.size() >= std::size(cases) + 3);
  uint64_t seed = 7500;
  for (const ConvGeom& g : all) {
    REQUIRE(detail::winograd_accepts(g));
    compare_fast_ref(g, false, seed += 10, wino);
    compare_fast_ref(g, true, seed += 10, wino);
  }
  const ConvGeom g = geom(2, 37, 41, 33, 40, 2, 1, 1, 1);
  compare_fast_ref(g, false, 13, wino);
  check_thread_independence(g, wino);
  // The dispatch takes the phases of a large enough up convolution here.
  CHECK(detail::use_winograd(geom(1, 56, 72, 128, 128, 2, 1, 1, 1), detail::Pass::Forward));
  CHECK_FALSE(detail::use_winograd(geom(1, 56, 72, 128, 128, 2, 2, 1, 1), detail::Pass::Forward));
}

TEST_CASE("tap-column passes match the reference, exactly on small integers") {
  uint64_t seed = 8000;
  int n = 0;
  for (const ConvGeom& g : shapes()) {
    ConvPath tap;
    if (detail::use_tap_columns(g, g.Cout))
      tap.forward = [](const ConvGeom& gg, const float* x, const float* w, float* y) {
        detail::conv2d_forward_tap_columns(gg, x, w, y, {});
      };
    if (detail::use_tap_columns(g, g.Cin)) tap.data = detail::conv2d_backward_data_tap_columns;
    if (!tap.forward && !tap.data) continue;
    compare_fast_ref(g, false, seed += 10, tap);
    compare_fast_ref(g, true, seed += 10, tap);
    ++n;
  }
  CHECK(n >= 10);
}

TEST_CASE("lane-packed pointwise products give the register-tiled micro-kernel's bits") {
  // The GEMMs run the micro-kernel (gemm_microkernel.h), one row per vector; the lane-packed products
  // must sum every element in the same order, so they agree bit for bit, activation and accumulation
  // included. Row counts off every tile size, one weight-gradient block (≤ 256 rows) at a time.
  const Epilogue eps[] = {Epilogue{}, Epilogue::leaky(0.2), Epilogue::relu()};
  uint64_t seed = 9000;
  int n = 0;
  for (int N : {1, 2, 4, 8, 16}) {
    if (!pointwise_narrow_fits(N)) continue;
    ++n;
    for (int K : {1, 3, N, 19})
      for (int M : {1, 5, 37, 255, 1000}) {
        INFO("M=" << M << " N=" << N << " K=" << K);
        auto a = random_vec<float>(size_t(M) * K, seed += 10, false);
        auto b = random_vec<float>(size_t(K) * N, seed + 1, false);
        auto c0 = random_vec<float>(size_t(M) * N, seed + 2, false);
        for (const Epilogue& e : eps)
          for (bool acc : {false, true}) {
            std::vector<float> lanes = c0, tiled = c0;
            pointwise_narrow(M, N, K, a.data(), K, b.data(), N, 1, lanes.data(), acc, e);
            sgemm(M, N, K, a.data(), K, b.data(), N, tiled.data(), N, acc, e);
            CHECK(std::memcmp(lanes.data(), tiled.data(), lanes.size() * sizeof(float)) == 0);
          }
        // B(k, n) = w[n][k]: backward-data's transposed weights.
        std::vector<float> lanes = c0, tiled = c0;
        pointwise_narrow(M, N, K, a.data(), K, b.data(), 1, K, lanes.data(), true);
        sgemm_nt(M, N, K, a.data(), K, b.data(), K, tiled.data(), N, true);
        CHECK(std::memcmp(lanes.data(), tiled.data(), lanes.size() * sizeof(float)) == 0);
        if (M > 256) continue;
        // part[ci][co] (+)= Σ_m x[m][ci]·dy[m][co], x with a row stride past its channels.
        const int Cin = K, ldx = K + 3;
        auto x = random_vec<float>(size_t(M) * ldx, seed + 3, false);
        auto dy = random_vec<float>(size_t(M) * N, seed + 4, false);
        for (bool acc : {false, true}) {
          std::vector<float> pl = random_vec<float>(size_t(Cin) * N, seed + 5, false), pt = pl;
          pointwise_narrow_wgrad(M, Cin, N, x.data(), ldx, dy.data(), pl.data(), acc);
          sgemm_tn(Cin, N, M, x.data(), ldx, dy.data(), N, pt.data(), N, acc);
          CHECK(std::memcmp(pl.data(), pt.data(), pl.size() * sizeof(float)) == 0);
        }
      }
  }
  CHECK(n == 2);  // two widths on every SIMD width: G = 2 and G = 4
  CHECK_THROWS_AS(pointwise_narrow(4, 3, 2, nullptr, 2, nullptr, 3, 1, nullptr, false), std::invalid_argument);
  // The dispatch takes these paths for the 1×1 layers of the sparse-to-dense pool (8 channels).
  for (const ConvGeom& g : shapes())
    if (g.KH == 1 && g.stride == 1 && pointwise_narrow_fits(g.Cout)) check_thread_independence(g, dispatched());
}

TEST_CASE("fused activation: conv2d_forward with an epilogue equals the conv followed by the activation, bit for bit") {
  const Epilogue eps[] = {Epilogue::leaky(0.2), Epilogue::relu(), Epilogue::leaky(0.0)};
  uint64_t seed = 5000;
  for (const ConvGeom& g : shapes()) {
    INFO(g.str());
    auto x = random_vec<float>(g.x_size(), seed += 10, false), w = random_vec<float>(g.w_size(), seed + 1, false);
    std::vector<float> plain(g.y_size());
    conv2d_forward(g, x.data(), w.data(), plain.data());
    for (const Epilogue& e : eps) {
      std::vector<float> fused(g.y_size(), 1e30f), expect = plain;
      conv2d_forward(g, x.data(), w.data(), fused.data(), e);
      apply_epilogue_ref(e, expect.data(), long(expect.size()));
      CHECK(std::memcmp(fused.data(), expect.data(), fused.size() * sizeof(float)) == 0);
    }
  }
  // Long vectors through the parallel SIMD pass used after depthwise convs.
  auto v = random_vec<float>(100003, 7, false), r = v;
  apply_epilogue(Epilogue::leaky(0.1), v.data(), long(v.size()));
  apply_epilogue_ref(Epilogue::leaky(0.1), r.data(), long(r.size()));
  CHECK(std::memcmp(v.data(), r.data(), v.size() * sizeof(float)) == 0);
  CHECK(Epilogue::leaky(0.2).apply(-1.0f) == 0.2f * -1.0f);
  CHECK(Epilogue::relu().apply(-3.0) == 0.0);
  CHECK(Epilogue{}.apply(-3.0f) == -3.0f);
}

TEST_CASE("conv2d and depthwise kernels are bitwise independent of the thread count") {
  const std::vector<ConvGeom> gs = {geom(2, 23, 31, 16, 24, 3, 1, 1, 1), geom(2, 24, 30, 24, 40, 3, 2, 1, 1),
                                    geom(2, 23, 31, 20, 36, 1, 1, 0, 1), geom(2, 23, 31, 32, 32, 3, 2, 1, 32),
                                    geom(1, 40, 40, 8, 12, 3, 1, 1, 2), geom(2, 23, 31, 24, 12, 3, 1, 1, 1),
                                    geom(2, 23, 31, 40, 36, 3, 1, 1, 1)};
  for (const ConvGeom& g : gs) check_thread_independence(g, dispatched());
}

TEST_CASE("depthwise kernels match their reference and the general reference") {
  const std::vector<ConvGeom> gs = {geom(2, 7, 9, 5, 5, 3, 1, 1, 5),    geom(1, 7, 9, 37, 37, 3, 2, 1, 37),
                                    geom(1, 9, 11, 16, 16, 5, 1, 2, 16), geom(2, 8, 6, 3, 3, 3, 2, 0, 3),
                                    geom(1, 7, 9, 48, 48, 7, 2, 3, 48)};
  uint64_t seed = 500;
  for (const ConvGeom& g : gs)
    for (bool small_int : {false, true}) {
      int bad_general = 0;
      INFO(g.str() << std::string(small_int ? " small-int" : " random"));
      auto x = random_vec<float>(g.x_size(), seed++, small_int), w = random_vec<float>(g.w_size(), seed++, small_int);
      auto dy = random_vec<float>(g.y_size(), seed++, small_int);
      std::vector<float> y(g.y_size());
      std::vector<double> yr(g.y_size()), yg(g.y_size());
      depthwise_forward(g, x.data(), w.data(), y.data());
      depthwise_forward_ref<double>(g, to_d(x).data(), to_d(w).data(), yr.data());
      conv2d_forward_ref<double>(g, to_d(x).data(), to_d(w).data(), yg.data());
      CHECK(mismatches(y, yr, small_int, 1e-5) == 0);
      CHECK(yr == yg);
      auto dx = random_vec<float>(g.x_size(), seed++, small_int);
      auto dxr = to_d(dx), dxg = to_d(dx);
      depthwise_backward_data(g, dy.data(), w.data(), dx.data());
      depthwise_backward_data_ref<double>(g, to_d(dy).data(), to_d(w).data(), dxr.data());
      conv2d_backward_data_ref<double>(g, to_d(dy).data(), to_d(w).data(), dxg.data());
      CHECK(mismatches(dx, dxr, small_int, 1e-5) == 0);
      for (size_t i = 0; i < dxg.size(); ++i) bad_general += std::abs(dxg[i] - dxr[i]) > 1e-12;
      CHECK(bad_general == 0);
      auto dw = random_vec<float>(g.w_size(), seed++, small_int);
      auto dwr = to_d(dw);
      depthwise_backward_weights(g, x.data(), dy.data(), dw.data());
      depthwise_backward_weights_ref<double>(g, to_d(x).data(), to_d(dy).data(), dwr.data());
      CHECK(mismatches(dw, dwr, small_int, 1e-4) == 0);
    }
  CHECK_THROWS_AS(depthwise_forward(geom(1, 5, 5, 4, 8, 3, 1, 1, 4), nullptr, nullptr, nullptr),
                  std::invalid_argument);
}

namespace {

// loss(x, w) = Σ r·forward(x, w); checks backward_data / backward_weights (with r as dy) against
// central differences in double precision.
void gradcheck(const ConvGeom& g,
               const std::function<void(const ConvGeom&, const double*, const double*, double*)>& fwd,
               const std::function<void(const ConvGeom&, const double*, const double*, double*)>& bwd_data,
               const std::function<void(const ConvGeom&, const double*, const double*, double*)>& bwd_w) {
  INFO(g.str());
  auto x = random_vec<double>(g.x_size(), 21, false), w = random_vec<double>(g.w_size(), 22, false);
  auto r = random_vec<double>(g.y_size(), 23, false);
  auto loss = [&](const std::vector<double>& xx, const std::vector<double>& ww) {
    std::vector<double> y(g.y_size());
    fwd(g, xx.data(), ww.data(), y.data());
    double s = 0;
    for (size_t i = 0; i < y.size(); ++i) s += r[i] * y[i];
    return s;
  };
  std::vector<double> dx(g.x_size(), 0.0), dw(g.w_size(), 0.0);
  bwd_data(g, r.data(), w.data(), dx.data());
  bwd_w(g, x.data(), r.data(), dw.data());
  const double h = 1e-5;
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    auto xp = x, xm = x;
    xp[i] += h, xm[i] -= h;
    worst = std::max(worst, std::abs((loss(xp, w) - loss(xm, w)) / (2 * h) - dx[i]) / (1 + std::abs(dx[i])));
  }
  for (size_t i = 0; i < w.size(); ++i) {
    auto wp = w, wm = w;
    wp[i] += h, wm[i] -= h;
    worst = std::max(worst, std::abs((loss(x, wp) - loss(x, wm)) / (2 * h) - dw[i]) / (1 + std::abs(dw[i])));
  }
  CHECK(worst < 1e-7);
}

}  // namespace

TEST_CASE("float64 gradient check of the reference convolutions") {
  for (const ConvGeom& g : {geom(1, 7, 9, 3, 5, 3, 1, 1, 1), geom(2, 7, 9, 3, 2, 3, 2, 1, 1),
                            geom(1, 6, 7, 4, 6, 3, 2, 1, 2), geom(1, 7, 5, 2, 3, 5, 1, 2, 1),
                            geom(1, 7, 9, 3, 5, 1, 2, 0, 1), geom(1, 6, 8, 3, 2, 4, 2, 1, 1, 3)})
    gradcheck(g, conv2d_forward_ref<double>, conv2d_backward_data_ref<double>, conv2d_backward_weights_ref<double>);
  for (const ConvGeom& g : {geom(1, 7, 9, 3, 3, 3, 1, 1, 3), geom(2, 7, 9, 5, 5, 3, 2, 1, 5)})
    gradcheck(g, depthwise_forward_ref<double>, depthwise_backward_data_ref<double>,
              depthwise_backward_weights_ref<double>);
}

TEST_CASE("conv2d rejects invalid geometry") {
  float buf[64] = {};
  CHECK_THROWS_AS(conv2d_forward(geom(1, 5, 5, 3, 4, 3, 1, 1, 2), buf, buf, buf), std::invalid_argument);
  CHECK_THROWS_AS(conv2d_forward(geom(1, 2, 2, 1, 1, 5, 1, 0, 1), buf, buf, buf), std::invalid_argument);
}
