// Stride-1 3×3 and 2×2 convolutions by F(2×2, 3×3) and F(2×2, 2×2) (the math is in conv2d_winograd.h).
#include "kernels/conv2d_winograd.h"

#include <algorithm>
#include <vector>

#include "kernels/gemm_microkernel.h"
#include "kernels/scratch.h"

namespace mondi::kernels::detail {

namespace {

// Below these sizes the weight transform and, for the weight gradient, its per-chunk partials cost more
// than the saved multiplies (measured in the student's training step: 2-4x slower at 14x18 and 28x36
// outputs with 256-768 channels, slower weight gradients at 56x72 with 384 channels).
constexpr int kMinChannels = 32;
constexpr long kMinTiles = 1000;         // forward, backward-data: about 64×64 outputs
constexpr long kMinTilesWeights = 2000;  // backward-weights: about 90×90 outputs

// in [N][Hin][Win][Ci] → out [N][Hout][Wout][Co]; out[r][q] reads in[r − pad + u][q − pad + t], u, t < R.
struct WinoConv {
  int N, Hin, Win, Ci, Hout, Wout, Co, pad;
};

// F(2×2, 3×3): 4×4 input patches, 16 products per tile.
struct F2x3 {
  static constexpr int kR = 3, kA = 4, kXi = 16;

  // v = Bᵀ d B.
  template <class T>
  static void input(const T (&d)[4][4], T (&v)[16]) {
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
  static void output(const T (&m)[16], T (&y)[2][2]) {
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
  static void weight(const float (&g)[3][3], float (&u)[16]) {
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

  // dm = A dy Aᵀ: the gradient reaching M from a tile's 2×2 output gradient.
  template <class T>
  static void output_gradient(const T (&dy)[2][2], T (&dm)[16]) {
    T r[4][2];
    for (int q = 0; q < 2; ++q) {
      r[0][q] = dy[0][q];
      r[1][q] = dy[0][q] + dy[1][q];
      r[2][q] = dy[0][q] - dy[1][q];
      r[3][q] = T(0.f) - dy[1][q];
    }
    for (int a = 0; a < 4; ++a) {
      dm[4 * a + 0] = r[a][0];
      dm[4 * a + 1] = r[a][0] + r[a][1];
      dm[4 * a + 2] = r[a][0] - r[a][1];
      dm[4 * a + 3] = T(0.f) - r[a][1];
    }
  }

  // dg = Gᵀ du G: the gradient reaching the 3×3 kernel from that of U = G g Gᵀ.
  static void weight_gradient(const float (&du)[16], float (&dg)[3][3]) {
    float s[3][4];
    for (int b = 0; b < 4; ++b) {
      s[0][b] = du[b] + 0.5f * (du[4 + b] + du[8 + b]);
      s[1][b] = 0.5f * (du[4 + b] - du[8 + b]);
      s[2][b] = 0.5f * (du[4 + b] + du[8 + b]) + du[12 + b];
    }
    for (int u = 0; u < 3; ++u) {
      dg[u][0] = s[u][0] + 0.5f * (s[u][1] + s[u][2]);
      dg[u][1] = 0.5f * (s[u][1] - s[u][2]);
      dg[u][2] = 0.5f * (s[u][1] + s[u][2]) + s[u][3];
    }
  }
};

// F(2×2, 2×2): 3×3 input patches, 9 products per tile; every transform only adds and subtracts.
struct F2x2 {
  static constexpr int kR = 2, kA = 3, kXi = 9;

  // v = Bᵀ d B.
  template <class T>
  static void input(const T (&d)[3][3], T (&v)[9]) {
    T t[3][3];
    for (int j = 0; j < 3; ++j) {
      t[0][j] = d[0][j] - d[1][j];
      t[1][j] = d[1][j];
      t[2][j] = d[2][j] - d[1][j];
    }
    for (int i = 0; i < 3; ++i) {
      v[3 * i + 0] = t[i][0] - t[i][1];
      v[3 * i + 1] = t[i][1];
      v[3 * i + 2] = t[i][2] - t[i][1];
    }
  }

  // y = Aᵀ m A.
  template <class T>
  static void output(const T (&m)[9], T (&y)[2][2]) {
    T s0[3], s1[3];
    for (int j = 0; j < 3; ++j) {
      s0[j] = m[j] + m[3 + j];
      s1[j] = m[3 + j] + m[6 + j];
    }
    y[0][0] = s0[0] + s0[1];
    y[0][1] = s0[1] + s0[2];
    y[1][0] = s1[0] + s1[1];
    y[1][1] = s1[1] + s1[2];
  }

  // u = G g Gᵀ.
  static void weight(const float (&g)[2][2], float (&u)[9]) {
    float t[3][2];
    for (int j = 0; j < 2; ++j) {
      t[0][j] = g[0][j];
      t[1][j] = g[0][j] + g[1][j];
      t[2][j] = g[1][j];
    }
    for (int i = 0; i < 3; ++i) {
      u[3 * i + 0] = t[i][0];
      u[3 * i + 1] = t[i][0] + t[i][1];
      u[3 * i + 2] = t[i][1];
    }
  }

  // dm = A dy Aᵀ.
  template <class T>
  static void output_gradient(const T (&dy)[2][2], T (&dm)[9]) {
    T r[3][2];
    for (int q = 0; q < 2; ++q) {
      r[0][q] = dy[0][q];
      r[1][q] = dy[0][q] + dy[1][q];
      r[2][q] = dy[1][q];
    }
    for (int a = 0; a < 3; ++a) {
      dm[3 * a + 0] = r[a][0];
      dm[3 * a + 1] = r[a][0] + r[a][1];
      dm[3 * a + 2] = r[a][1];
    }
  }

  // dg = Gᵀ du G.
  static void weight_gradient(const float (&du)[9], float (&dg)[2][2]) {
    float s[2][3];
    for (int b = 0; b < 3; ++b) {
      s[0][b] = du[b] + du[3 + b];
      s[1][b] = du[3 + b] + du[6 + b];
    }
    for (int u = 0; u < 2; ++u) {
      dg[u][0] = s[u][0] + s[u][1];
      dg[u][1] = s[u][1] + s[u][2];
    }
  }
};

// Vector lanes or one float, with the same loads and stores.
inline vfloat load(const float* p, vfloat) { return vfloat::load_unaligned(p); }
inline float load(const float* p, float) { return *p; }
inline void store(float* p, vfloat v) { v.store_unaligned(p); }
inline void store(float* p, float v) { *p = v; }
inline vfloat act(const Epilogue& ep, vfloat v) { return activate(ep, v); }
inline float act(const Epilogue& ep, float v) { return ep.apply(v); }

// The tiles of all images in one flat order: tile f is (n, ty, tx), 2×2 outputs from (2ty, 2tx).
struct Tiles {
  int th, tw;
  long count;
  Tiles(const WinoConv& wc, int N) : th((wc.Hout + 1) / 2), tw((wc.Wout + 1) / 2), count(long(N) * th * tw) {}
  int n(long f) const { return int(f / (long(th) * tw)); }
  int ty(long f) const { return int(f / tw % th); }
  int tx(long f) const { return int(f % tw); }
};

// V[ξ][t][i] = (Bᵀ d B)_ξ for the α×α input patches d of tiles f0 .. f0 + nt − 1 (rows kT apart per ξ);
// pixels outside the image read as zero.
template <class F>
void transform_tiles(const WinoConv& wc, const Tiles& tl, const float* in, long f0, int nt, int kT, const float* z,
                     float* V) {
  constexpr int A = F::kA;
  const int Ci = wc.Ci;
  for (int t = 0; t < nt; ++t) {
    const int n = tl.n(f0 + t), iy0 = 2 * tl.ty(f0 + t) - wc.pad, ix0 = 2 * tl.tx(f0 + t) - wc.pad;
    const float* px[A][A];
    for (int a = 0; a < A; ++a)
      for (int b = 0; b < A; ++b) {
        const int iy = iy0 + a, ix = ix0 + b;
        px[a][b] = iy >= 0 && iy < wc.Hin && ix >= 0 && ix < wc.Win ? in + ((long(n) * wc.Hin + iy) * wc.Win + ix) * Ci
                                                                   : z;
      }
    auto chunk = [&](int i, auto lanes) {
      using T = decltype(lanes);
      T d[A][A], v[F::kXi];
      for (int a = 0; a < A; ++a)
        for (int b = 0; b < A; ++b) d[a][b] = load(px[a][b] + i, lanes);
      F::input(d, v);
      for (int xi = 0; xi < F::kXi; ++xi) store(V + (long(xi) * kT + t) * Ci + i, v[xi]);
    };
    int i = 0;
    for (; i + L <= Ci; i += L) chunk(i, vfloat(0.f));
    for (; i < Ci; ++i) chunk(i, 0.f);
  }
}

// Tiles per work item, so that V and M (or the packed dM) of one item stay within the L2 cache.
int tiles_per_item(int Ci, int Co) { return Ci + Co <= 384 ? 48 : 24; }

// Multiply-adds of the direct convolution a pass replaces (the parallel-threshold measure).
double direct_macs(const Tiles& tl, int R, int Ci, int Co) { return 4.0 * R * R * tl.count * Ci * Co; }

// weight(u, t, i, c) multiplies in[n, r − pad + u, q − pad + t, i] into out[n, r, q, c].
template <class F, class Weight>
void run_winograd(const WinoConv& wc, const float* in, Weight weight, float* out, bool accumulate,
                  const Epilogue& ep) {
  constexpr int R = F::kR, X = F::kXi;
  const int Ci = wc.Ci, Co = wc.Co;
  // U_ξ packed as the micro-kernel's B panels: [ξ][panel][Ci][nr], zero past the last column.
  const std::vector<Panel> panels = make_panels(Co);
  const int np = int(panels.size());
  std::vector<long> poff(np + 1, 0);
  for (int p = 0; p < np; ++p) poff[p + 1] = poff[p] + long(Ci) * panels[p].nr();
  const long per_xi = poff[np];
  float* U = thread_scratch(ScratchSlot::ConvWeightPanels).get(size_t(X * per_xi));
  const bool par_u = double(X) * Ci * Co > 1e5;
#pragma omp parallel for schedule(static) if (par_u)
  for (int i = 0; i < Ci; ++i)
    for (int p = 0; p < np; ++p) {
      const Panel& pn = panels[p];
      float* row = U + poff[p] + long(i) * pn.nr();  // row i of panel p for ξ = 0; ξ adds per_xi
      for (int col = 0; col < pn.nr(); ++col) {
        float g[R][R], u[X] = {};
        if (col < pn.ncols) {
          for (int a = 0; a < R; ++a)
            for (int b = 0; b < R; ++b) g[a][b] = weight(a, b, i, pn.n0 + col);
          F::weight(g, u);
        }
        for (int xi = 0; xi < X; ++xi) row[xi * per_xi + col] = u[xi];
      }
    }

  const Tiles tl(wc, wc.N);
  const int kT = tiles_per_item(Ci, Co);
  const long items = (tl.count + kT - 1) / kT;
  const float* z = zeros(size_t(Ci));
  const bool par = direct_macs(tl, R, Ci, Co) > 2e5;
#pragma omp parallel for schedule(dynamic, 1) if (par)
  for (long it = 0; it < items; ++it) {
    const long f0 = it * kT;
    const int nt = int(std::min<long>(kT, tl.count - f0));
    float* V = thread_scratch(ScratchSlot::WinogradTiles).get(size_t(X) * kT * Ci);
    float* M = thread_scratch(ScratchSlot::WinogradProducts).get(size_t(X) * kT * Co);
    transform_tiles<F>(wc, tl, in, f0, nt, kT, z, V);
    for (int xi = 0; xi < X; ++xi)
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
      const int n = tl.n(f0 + t), oy0 = 2 * tl.ty(f0 + t), ox0 = 2 * tl.tx(f0 + t);
      auto chunk = [&](int c, auto lanes) {
        using T = decltype(lanes);
        T m[X], y[2][2];
        for (int xi = 0; xi < X; ++xi) m[xi] = load(M + (long(xi) * kT + t) * Co + c, lanes);
        F::output(m, y);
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

template <class F>
void forward(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep) {
  constexpr int R = F::kR;
  const WinoConv wc{g.N, g.H, g.W, g.Cin, g.Ho(), g.Wo(), g.Cout, g.pad};
  const int Ci = g.Cin, Co = g.Cout;
  run_winograd<F>(
      wc, x, [=](int u, int t, int i, int c) { return w[((long(u) * R + t) * Ci + i) * Co + c]; }, y, false, ep);
}

template <class F>
void backward_data(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate) {
  constexpr int R = F::kR;
  const WinoConv wc{g.N, g.Ho(), g.Wo(), g.Cout, g.H, g.W, g.Cin, R - 1 - g.pad};
  const int Ci = g.Cin, Co = g.Cout;
  run_winograd<F>(
      wc, dy,
      [=](int u, int t, int co, int ci) { return w[((long(R - 1 - u) * R + (R - 1 - t)) * Ci + ci) * Co + co]; }, dx,
      accumulate, Epilogue{});
}

// dw[u][t][i][c] += Σ_tiles (Gᵀ [ (A dY Aᵀ) ⊙ (Bᵀ d B) ] G)[u][t], the adjoint of the forward product:
// for each ξ, dU_ξ[i][c] = Σ_tiles V_ξ[tile][i] · dM_ξ[tile][c], a GEMM reducing over tiles. The work
// items (tile runs, as in the forward pass) are split into nc chunks fixed by the shape; each chunk sums
// its items in order into its own partial dU, and the partials are added in chunk order.
template <class F>
void backward_weights(const ConvGeom& g, const float* x, const float* dy, float* dw) {
  constexpr int R = F::kR, X = F::kXi;
  const WinoConv wc{g.N, g.H, g.W, g.Cin, g.Ho(), g.Wo(), g.Cout, g.pad};
  const int Ci = g.Cin, Co = g.Cout;
  const std::vector<Panel> panels = make_panels(Co);
  const int np = int(panels.size());
  const Tiles tl(wc, wc.N);
  const int kT = 2 * tiles_per_item(Ci, Co);  // the reduction length of one micro-kernel call
  const long items = (tl.count + kT - 1) / kT;
  const long S = long(X) * Ci * Co;  // floats of one partial dU [ξ][i][c]
  const int nc = int(std::max<long>(1, std::min<long>({items, 8L, (1L << 23) / S})));
  float* part = thread_scratch(ScratchSlot::WinogradPartials).get(size_t(nc * S));
  long dm_len = 0;  // packed dM: [ξ][panel][kT][nr]
  std::vector<long> doff(np + 1, 0);
  for (int p = 0; p < np; ++p) doff[p + 1] = doff[p] + long(kT) * panels[p].nr();
  dm_len = X * doff[np];
  const float* z = zeros(size_t(Ci));
  const bool par = direct_macs(tl, R, Ci, Co) > 2e5;
#pragma omp parallel for schedule(dynamic, 1) if (par)
  for (int ch = 0; ch < nc; ++ch) {
    float* V = thread_scratch(ScratchSlot::WinogradTiles).get(size_t(X) * kT * Ci + kMaxMR);
    float* dM = thread_scratch(ScratchSlot::WinogradProducts).get(size_t(dm_len));
    float* P = part + ch * S;
    const long it0 = items * ch / nc, it1 = items * (ch + 1) / nc;
    for (long it = it0; it < it1; ++it) {
      const long f0 = it * kT;
      const int nt = int(std::min<long>(kT, tl.count - f0));
      transform_tiles<F>(wc, tl, x, f0, nt, kT, z, V);
      for (int t = 0; t < nt; ++t) {
        const int n = tl.n(f0 + t), oy0 = 2 * tl.ty(f0 + t), ox0 = 2 * tl.tx(f0 + t);
        auto chunk = [&](int c, auto lanes) {
          using T = decltype(lanes);
          T d[2][2], m[X];
          for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b)
              d[a][b] = oy0 + a < wc.Hout && ox0 + b < wc.Wout
                            ? load(dy + ((long(n) * wc.Hout + oy0 + a) * wc.Wout + ox0 + b) * Co + c, lanes)
                            : T(0.f);
          F::output_gradient(d, m);
          for (int p = 0; p < np; ++p) {
            if (c < panels[p].n0 || c >= panels[p].n0 + panels[p].ncols) continue;
            const int col = c - panels[p].n0, nr = panels[p].nr();
            for (int xi = 0; xi < X; ++xi) store(dM + xi * doff[np] + doff[p] + long(t) * nr + col, m[xi]);
          }
        };
        // Column panels start at multiples of L, so a whole vector never straddles two of them.
        int c = 0;
        for (; c + L <= Co; c += L) chunk(c, vfloat(0.f));
        for (; c < Co; ++c) chunk(c, 0.f);
        for (int p = 0; p < np; ++p)
          for (int col = panels[p].ncols; col < panels[p].nr(); ++col)
            for (int xi = 0; xi < X; ++xi) dM[xi * doff[np] + doff[p] + long(t) * panels[p].nr() + col] = 0.f;
      }
      const bool acc = it != it0;
      for (int xi = 0; xi < X; ++xi)
        for (int p = 0; p < np; ++p) {
          const Panel& pn = panels[p];
          const int mr = pn.mr();
          float* c[kMaxMR];
          for (int i0 = 0; i0 < Ci; i0 += mr) {
            const int mrows = std::min(mr, Ci - i0);
            for (int m = 0; m < mr; ++m) c[m] = P + (long(xi) * Ci + i0 + std::min(m, mrows - 1)) * Co + pn.n0;
            run_packed(pn, nt, V + long(xi) * kT * Ci + i0, Ci, dM + xi * doff[np] + doff[p], c, mrows, acc);
          }
        }
    }
  }
  // Partials in chunk order, then dg = Gᵀ dU G added into dw.
#pragma omp parallel for schedule(static) if (par)
  for (int i = 0; i < Ci; ++i) {
    for (int ch = 1; ch < nc; ++ch)
      for (int xi = 0; xi < X; ++xi) {
        float* a = part + (long(xi) * Ci + i) * Co;
        const float* b = part + ch * S + (long(xi) * Ci + i) * Co;
        for (int c = 0; c < Co; ++c) a[c] += b[c];
      }
    for (int c = 0; c < Co; ++c) {
      float du[X], dg[R][R];
      for (int xi = 0; xi < X; ++xi) du[xi] = part[(long(xi) * Ci + i) * Co + c];
      F::weight_gradient(du, dg);
      for (int u = 0; u < R; ++u)
        for (int t = 0; t < R; ++t) dw[((long(u) * R + t) * Ci + i) * Co + c] += dg[u][t];
    }
  }
}

}  // namespace

bool winograd_accepts(const ConvGeom& g) {
  return g.groups == 1 && g.stride == 1 && g.KH == g.KW && (g.KH == 3 || g.KH == 2);
}

bool use_winograd(const ConvGeom& g, Pass pass) {
  if (!winograd_accepts(g) || g.Cin < kMinChannels || g.Cout < kMinChannels) return false;
  const long tiles = long(g.N) * ((g.Ho() + 1) / 2) * ((g.Wo() + 1) / 2);
  return tiles >= (pass == Pass::Weights ? kMinTilesWeights : kMinTiles);
}

void conv2d_forward_winograd(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep) {
  g.KH == 3 ? forward<F2x3>(g, x, w, y, ep) : forward<F2x2>(g, x, w, y, ep);
}

void conv2d_backward_data_winograd(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate) {
  g.KH == 3 ? backward_data<F2x3>(g, dy, w, dx, accumulate) : backward_data<F2x2>(g, dy, w, dx, accumulate);
}

void conv2d_backward_weights_winograd(const ConvGeom& g, const float* x, const float* dy, float* dw) {
  g.KH == 3 ? backward_weights<F2x3>(g, x, dy, dw) : backward_weights<F2x2>(g, x, dy, dw);
}

}  // namespace mondi::kernels::detail
