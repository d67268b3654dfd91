// Stride-1 3×3 convolutions by F(2×2, 3×3) (the math is in conv2d_winograd.h).
#include "kernels/conv2d_winograd.h"

#include <algorithm>
#include <vector>

#include "kernels/gemm_microkernel.h"
#include "kernels/scratch.h"

namespace mondi::kernels::detail {

namespace {

constexpr int kMinChannels = 32;

// in [N][Hin][Win][Ci] → out [N][Hout][Wout][Co]; out[r][q] reads in[r − pad + u][q − pad + t], u, t < 3.
struct WinoConv {
  int N, Hin, Win, Ci, Hout, Wout, Co, pad;
};

// v = Bᵀ d B.
template <class T>
inline void input_transform(const T (&d)[4][4], T (&v)[16]) {
  T t[4][4];
  for (int j = 0; j < 4; ++j) {
    t[0][j] = d[0][j] - d[2][j];
    t[1][j] = d[1][j] + d[2][j];
    t[2][j] = d[2][j] - d[1][j];
    t[3][j] = d[1][j] - d[3][j];
  }
  for (int i = 0; i < 4; ++i) {
    v[4 * i + 0] = t[i][0] - t[i][2];
    v[4 * i + 1] = t[i][1] + t[i][2];
    v[4 * i + 2] = t[i][2] - t[i][1];
    v[4 * i + 3] = t[i][1] - t[i][3];
  }
}

// y = Aᵀ m A.
template <class T>
inline void output_transform(const T (&m)[16], T (&y)[2][2]) {
  T s0[4], s1[4];
  for (int j = 0; j < 4; ++j) {
    s0[j] = m[j] + m[4 + j] + m[8 + j];
    s1[j] = m[4 + j] - m[8 + j] - m[12 + j];
  }
  y[0][0] = s0[0] + s0[1] + s0[2];
  y[0][1] = s0[1] - s0[2] - s0[3];
  y[1][0] = s1[0] + s1[1] + s1[2];
  y[1][1] = s1[1] - s1[2] - s1[3];
}

// u = G g Gᵀ.
inline void weight_transform(const float (&g)[3][3], float (&u)[16]) {
  float t[4][3];
  for (int j = 0; j < 3; ++j) {
    t[0][j] = g[0][j];
    t[1][j] = 0.5f * (g[0][j] + g[1][j] + g[2][j]);
    t[2][j] = 0.5f * (g[0][j] - g[1][j] + g[2][j]);
    t[3][j] = g[2][j];
  }
  for (int i = 0; i < 4; ++i) {
    u[4 * i + 0] = t[i][0];
    u[4 * i + 1] = 0.5f * (t[i][0] + t[i][1] + t[i][2]);
    u[4 * i + 2] = 0.5f * (t[i][0] - t[i][1] + t[i][2]);
    u[4 * i + 3] = t[i][2];
  }
}

// Vector lanes or one float, with the same loads and stores.
inline vfloat load(const float* p, vfloat) { return vfloat::load_unaligned(p); }
inline float load(const float* p, float) { return *p; }
inline void store(float* p, vfloat v) { v.store_unaligned(p); }
inline void store(float* p, float v) { *p = v; }
inline vfloat act(const Epilogue& ep, vfloat v) { return activate(ep, v); }
inline float act(const Epilogue& ep, float v) { return ep.apply(v); }

// weight(u, t, i, c) multiplies in[n, r − pad + u, q − pad + t, i] into out[n, r, q, c].
template <class Weight>
void run_winograd(const WinoConv& wc, const float* in, Weight weight, float* out, bool accumulate,
                  const Epilogue& ep) {
  const int Ci = wc.Ci, Co = wc.Co;
  // U_ξ packed as the micro-kernel's B panels: [ξ][panel][Ci][nr], zero past the last column.
  const std::vector<Panel> panels = make_panels(Co);
  const int np = int(panels.size());
  std::vector<long> poff(np + 1, 0);
  for (int p = 0; p < np; ++p) poff[p + 1] = poff[p] + long(Ci) * panels[p].nr();
  const long per_xi = poff[np];
  float* U = thread_scratch(ScratchSlot::ConvWeightPanels).get(size_t(16 * per_xi));
  std::fill(U, U + 16 * per_xi, 0.f);
  for (int p = 0; p < np; ++p)
    for (int c = panels[p].n0; c < panels[p].n0 + panels[p].ncols; ++c)
      for (int i = 0; i < Ci; ++i) {
        float g[3][3], u[16];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) g[a][b] = weight(a, b, i, c);
        weight_transform(g, u);
        for (int xi = 0; xi < 16; ++xi) U[xi * per_xi + poff[p] + long(i) * panels[p].nr() + (c - panels[p].n0)] = u[xi];
      }

  const int th = (wc.Hout + 1) / 2, tw = (wc.Wout + 1) / 2;
  const int kT = Ci + Co <= 384 ? 48 : 24;  // tiles per work item: V and M stay within the L2 cache
  const int nb = (tw + kT - 1) / kT, items = wc.N * th * nb;
  const float* z = zeros(size_t(Ci));
  const bool par = 36.0 * wc.N * th * tw * Ci * Co > 2e5;
#pragma omp parallel for schedule(dynamic, 1) if (par)
  for (int it = 0; it < items; ++it) {
    const int n = it / (th * nb), ty = it / nb % th, t0 = it % nb * kT, nt = std::min(kT, tw - t0);
    float* V = thread_scratch(ScratchSlot::WinogradTiles).get(size_t(16) * kT * Ci);
    float* M = thread_scratch(ScratchSlot::WinogradProducts).get(size_t(16) * kT * Co);
    const int iy0 = 2 * ty - wc.pad;
    for (int t = 0; t < nt; ++t) {
      const int ix0 = 2 * (t0 + t) - wc.pad;
      const float* px[4][4];
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          const int iy = iy0 + a, ix = ix0 + b;
          px[a][b] = iy >= 0 && iy < wc.Hin && ix >= 0 && ix < wc.Win
                         ? in + ((long(n) * wc.Hin + iy) * wc.Win + ix) * Ci
                         : z;
        }
      auto chunk = [&](int i, auto lanes) {
        using T = decltype(lanes);
        T d[4][4], v[16];
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) d[a][b] = load(px[a][b] + i, lanes);
        input_transform(d, v);
        for (int xi = 0; xi < 16; ++xi) store(V + (long(xi) * kT + t) * Ci + i, v[xi]);
      };
      int i = 0;
      for (; i + L <= Ci; i += L) chunk(i, vfloat(0.f));
      for (; i < Ci; ++i) chunk(i, 0.f);
    }
    for (int xi = 0; xi < 16; ++xi)
      for (int p = 0; p < np; ++p) {
        const Panel& pn = panels[p];
        const int mr = pn.mr();
        const float* a[kMaxMR];
        float* c[kMaxMR];
        for (int m0 = 0; m0 < nt; m0 += mr) {
          const int mrows = std::min(mr, nt - m0);
          for (int m = 0; m < mr; ++m) {
            a[m] = m < mrows ? V + (long(xi) * kT + m0 + m) * Ci : z;
            c[m] = M + (long(xi) * kT + m0 + std::min(m, mrows - 1)) * Co + pn.n0;
          }
          run_rows(pn, 1, &Ci, a, U + xi * per_xi + poff[p], c, mrows, false);
        }
      }
    for (int t = 0; t < nt; ++t) {
      const int ox0 = 2 * (t0 + t), oy0 = 2 * ty;
      auto chunk = [&](int c, auto lanes) {
        using T = decltype(lanes);
        T m[16], y[2][2];
        for (int xi = 0; xi < 16; ++xi) m[xi] = load(M + (long(xi) * kT + t) * Co + c, lanes);
        output_transform(m, y);
        for (int a = 0; a < 2 && oy0 + a < wc.Hout; ++a)
          for (int b = 0; b < 2 && ox0 + b < wc.Wout; ++b) {
            float* o = out + ((long(n) * wc.Hout + oy0 + a) * wc.Wout + ox0 + b) * Co + c;
            store(o, accumulate ? load(o, lanes) + y[a][b] : act(ep, y[a][b]));
          }
      };
      int c = 0;
      for (; c + L <= Co; c += L) chunk(c, vfloat(0.f));
      for (; c < Co; ++c) chunk(c, 0.f);
    }
  }
}

}  // namespace

bool use_winograd(const ConvGeom& g) {
  return g.groups == 1 && g.stride == 1 && g.KH == 3 && g.KW == 3 && g.Cin >= kMinChannels &&
         g.Cout >= kMinChannels;
}

void conv2d_forward_winograd(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep) {
  const WinoConv wc{g.N, g.H, g.W, g.Cin, g.Ho(), g.Wo(), g.Cout, g.pad};
  const int Ci = g.Cin, Co = g.Cout;
  run_winograd(
      wc, x, [=](int u, int t, int i, int c) { return w[((long(u) * 3 + t) * Ci + i) * Co + c]; }, y, false, ep);
}

void conv2d_backward_data_winograd(const ConvGeom& g, const float* dy, const float* w, float* dx) {
  const WinoConv wc{g.N, g.Ho(), g.Wo(), g.Cout, g.H, g.W, g.Cin, 2 - g.pad};
  const int Ci = g.Cin, Co = g.Cout;
  run_winograd(
      wc, dy, [=](int u, int t, int co, int ci) { return w[((long(2 - u) * 3 + (2 - t)) * Ci + ci) * Co + co]; },
      dx, true, Epilogue{});
}

}  // namespace mondi::kernels::detail
