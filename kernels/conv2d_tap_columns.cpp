// Stride-1 convolutions with few output channels: the taps of a kernel row in the GEMM columns
// (the math is in conv2d_tap_columns.h).
#include "kernels/conv2d_tap_columns.h"

#include <algorithm>
#include <vector>

#include "kernels/gemm_microkernel.h"
#include "kernels/scratch.h"

namespace mondi::kernels::detail {

namespace {

constexpr int kMaxKH = 64;  // kernel rows a row product can take

vfloat lane_index() {
  alignas(64) float v[L];
  for (int i = 0; i < L; ++i) v[i] = float(i);
  return vfloat::load_aligned(v);
}

// One stride-1 convolution as seen by the row GEMM: in [N][Hin][Win][Ci] → out [N][Hout][Wout][Co],
// out row r reads in rows r − pu + u (u < KH) and out column q reads in columns q − pt + t (t < KW).
struct RowConv {
  int N, Hin, Win, Ci, Hout, Wout, Co, KH, KW, pu, pt;
};

// weight(u, t, i, c) multiplies in[n, r − pu + u, q − pt + t, i] into out[n, r, q, c].
template <class Weight>
void run_row_conv(const RowConv& rc, const float* in, Weight weight, float* out, bool accumulate,
                  const Epilogue& ep) {
  const int ncol = rc.KW * rc.Co, K = rc.KH * rc.Ci;
  const std::vector<Panel> panels = make_panels(ncol);
  std::vector<long> off(panels.size() + 1, 0);
  for (size_t p = 0; p < panels.size(); ++p) off[p + 1] = off[p] + long(K) * panels[p].nr();
  float* B = thread_scratch(ScratchSlot::ConvWeightPanels).get(size_t(off.back()));
  for (size_t p = 0; p < panels.size(); ++p) {
    const Panel& pn = panels[p];
    float* d = B + off[p];
    for (int u = 0; u < rc.KH; ++u)
      for (int i = 0; i < rc.Ci; ++i, d += pn.nr()) {
        int n = 0;
        for (; n < pn.ncols; ++n) d[n] = weight(u, (pn.n0 + n) / rc.Co, i, (pn.n0 + n) % rc.Co);
        for (; n < pn.nr(); ++n) d[n] = 0.f;
      }
  }
  const float* z = zeros(size_t(rc.Ci));
  const int rows = rc.N * rc.Hout;
  const bool par = double(rows) * rc.Wout * K * ncol > 2e5;
  const xsimd::batch_bool<float> live = lane_index() < vfloat(float(rc.Co));  // the lanes of one pixel
#pragma omp parallel for schedule(dynamic, 1) if (par)
  for (int row = 0; row < rows; ++row) {
    const int n = row / rc.Hout, r = row % rc.Hout;
    // U [Win][ncol], plus one vector of slack for the combine's whole-vector loads.
    float* U = thread_scratch(ScratchSlot::TapColumnRows).get(size_t(rc.Win) * ncol + L);
    thread_local std::vector<const float*> a;
    thread_local std::vector<int> len;
    // Every row of a tile reads the same input rows, so rows outside the image drop out whole, with
    // their rows of B (gathered once per output row and panel).
    int nseg = 0;
    int us[kMaxKH];
    for (int u = 0; u < rc.KH; ++u) {
      const int iy = r - rc.pu + u;
      if (iy >= 0 && iy < rc.Hin) us[nseg++] = u;
    }
    for (size_t p = 0; p < panels.size(); ++p) {
      const Panel& pn = panels[p];
      const int mr = pn.mr();
      const long seg_b = long(rc.Ci) * pn.nr();  // floats of B per segment
      const float* Bp = B + off[p];
      if (nseg < rc.KH) {
        float* Bs = thread_scratch(ScratchSlot::TapColumnPanel).get(size_t(nseg) * seg_b + 1);
        for (int s = 0; s < nseg; ++s) copy_floats(Bs + s * seg_b, Bp + us[s] * seg_b, int(seg_b));
        Bp = Bs;
      }
      a.resize(size_t(nseg) * mr + 1);
      len.assign(size_t(nseg) + 1, rc.Ci);
      float* c[kMaxMR];
      for (int j0 = 0; j0 < rc.Win; j0 += mr) {
        const int mrows = std::min(mr, rc.Win - j0);
        for (int m = 0; m < mrows; ++m) c[m] = U + long(j0 + m) * ncol + pn.n0;
        for (int s = 0; s < nseg; ++s) {
          const float* base = in + ((long(n) * rc.Hin + r - rc.pu + us[s]) * rc.Win + j0) * rc.Ci;
          for (int m = 0; m < mr; ++m) a[size_t(s) * mr + m] = m < mrows ? base + long(m) * rc.Ci : z;
        }
        run_rows(pn, nseg, len.data(), a.data(), Bp, c, mrows, false);
      }
    }
    // out[q][c] (+)= φ(Σ_t U[q − pt + t][t][c]), t ascending over the columns inside the input. With
    // C < L one vector holds a pixel: it is stored whole, its lanes past C (zeroed) spilling into the next
    // pixel, which is written after it; the last pixels of the row, whose spill would leave it, go lane by lane.
    float* o = out + (long(n) * rc.Hout + r) * rc.Wout * rc.Co;
    alignas(64) float sum[L];
    for (int q = 0; q < rc.Wout; ++q, o += rc.Co) {
      const int t0 = std::max(0, rc.pt - q), t1 = std::min(rc.KW, rc.Win + rc.pt - q);
      vfloat s(0.f);
      for (int t = t0; t < t1; ++t) s += vfloat::load_unaligned(U + long(q - rc.pt + t) * ncol + t * rc.Co);
      s = xsimd::select(live, s, vfloat(0.f));
      if (long(rc.Wout - q) * rc.Co >= L) {
        (accumulate ? vfloat::load_unaligned(o) + s : activate(ep, s)).store_unaligned(o);
        continue;
      }
      s.store_aligned(sum);
      for (int c = 0; c < rc.Co; ++c) o[c] = accumulate ? o[c] + sum[c] : ep.apply(sum[c]);
    }
  }
}

}  // namespace

bool use_tap_columns(const ConvGeom& g, int C) {
  return g.groups == 1 && g.stride == 1 && g.KW > 1 && g.KH <= kMaxKH && C <= L;
}

void conv2d_forward_tap_columns(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep) {
  const RowConv rc{g.N, g.H, g.W, g.Cin, g.Ho(), g.Wo(), g.Cout, g.KH, g.KW, g.pad, g.pad};
  const int KW = g.KW, Ci = g.Cin, Co = g.Cout;
  run_row_conv(
      rc, x, [=](int u, int t, int i, int c) { return w[((long(u) * KW + t) * Ci + i) * Co + c]; }, y, false, ep);
}

void conv2d_backward_data_tap_columns(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate) {
  const RowConv rc{g.N, g.Ho(), g.Wo(), g.Cout, g.H, g.W, g.Cin, g.KH, g.KW, g.KH - 1 - g.pad, g.KW - 1 - g.pad};
  const int KH = g.KH, KW = g.KW, Ci = g.Cin, Co = g.Cout;
  run_row_conv(
      rc, dy,
      [=](int u, int t, int co, int ci) { return w[((long(KH - 1 - u) * KW + (KW - 1 - t)) * Ci + ci) * Co + co]; },
      dx, accumulate, Epilogue{});
}

}  // namespace mondi::kernels::detail
