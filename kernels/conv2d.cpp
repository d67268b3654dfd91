// Fast convolutions as implicit GEMMs on the register-tiled micro-kernel (gemm_microkernel.h).
//
// forward:          rows = output pixels, columns = output channels of a group, k = (ky, kx, ci); the
//                   micro-kernel reads each input pixel's channel vector in place through row pointers
//                   (a whole kernel row of taps is one contiguous segment when it lies inside the image).
// backward_data:    input pixels are taken one stride-phase class (iy mod s, ix mod s) at a time, so every
//                   pixel of a class has the same contributing taps; rows = input pixels of the class,
//                   columns = input channels, k = (ky, kx descending, co) over the class's taps.
// backward_weights: rows = (ky, kx, ci), columns = co, k = output pixels, reduced in fixed chunks of
//                   pixels (by shape) whose partial sums are added in chunk order.
#include "kernels/conv2d.h"

#include <algorithm>
#include <vector>

#include "kernels/depthwise.h"
#include "kernels/gemm.h"
#include "kernels/gemm_microkernel.h"
#include "kernels/scratch.h"

namespace mondi::kernels {

using namespace detail;

namespace {

constexpr int kRowBlock = 96;        // output rows per parallel work item (a multiple of every MR)
constexpr long kMinChunk = 1024;     // backward_weights: minimum pixels per reduction chunk
constexpr int kMaxChunks = 64;       // ... and at most this many chunks
constexpr long kPartialBudget = 1L << 23;  // floats of partial sums allowed for the chunks
constexpr int kKBlock = 256;         // backward_weights: pixels packed per micro-kernel call
constexpr int kPackGroup = 4;        // backward_weights: row blocks of kPackRows per work item

bool is_pointwise(const ConvGeom& g) {
  return g.KH == 1 && g.KW == 1 && g.stride == 1 && g.pad == 0 && g.groups == 1;
}

struct PackedB {
  std::vector<Panel> panels;
  std::vector<long> off;
  float* data;
};

PackedB layout_panels(int N, int K, Scratch& s) {
  PackedB b{make_panels(N), {}, nullptr};
  b.off.assign(b.panels.size() + 1, 0);
  for (size_t p = 0; p < b.panels.size(); ++p) b.off[p + 1] = b.off[p] + long(K) * b.panels[p].nr();
  b.data = s.get(size_t(b.off.back()) + 1);
  return b;
}

template <class V>
V& tl_vec(int slot) {
  thread_local V v[4];
  return v[slot];
}

}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, float* y) {
  g.validate();
  if (g.depthwise()) return depthwise_forward(g, x, w, y);
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  const int P = g.N * Ho * Wo;
  if (is_pointwise(g)) return sgemm(P, g.Cout, g.Cin, x, g.Cin, w, g.Cout, y, g.Cout, false);
  const int K = g.KH * g.KW * cig, s = g.stride, pd = g.pad;
  const bool merge = g.groups == 1;
  const float* z = zeros(size_t(g.KW) * cig);
  PackedB B = layout_panels(cog, K, thread_scratch(5));
  const int np = int(B.panels.size()), nblk = (P + kRowBlock - 1) / kRowBlock;
  const bool par = g.macs() > 2e5;
  for (int gi = 0; gi < g.groups; ++gi) {
#pragma omp parallel for schedule(static) if (par && np > 1)
    for (int p = 0; p < np; ++p) pack_b(B.panels[p], K, w + gi * cog, g.Cout, 1, B.data + B.off[p]);
#pragma omp parallel for schedule(dynamic, 1) if (par)
    for (int it = 0; it < nblk * np; ++it) {
      const Panel& pn = B.panels[it % np];
      const int mr = pn.mr(), blk = it / np;
      auto& a = tl_vec<std::vector<const float*>>(0);
      auto& len = tl_vec<std::vector<int>>(0);
      a.resize(size_t(g.KH) * g.KW * mr);
      len.resize(size_t(g.KH) * g.KW);
      float* c[kMaxMR];
      int nb[kMaxMR], oyv[kMaxMR], oxv[kMaxMR];
      const int mend = std::min(P, (blk + 1) * kRowBlock);
      for (int m0 = blk * kRowBlock; m0 < mend; m0 += mr) {
        const int mrows = std::min(mr, mend - m0);
        for (int m = 0; m < mrows; ++m) {
          const int pix = m0 + m;
          oxv[m] = pix % Wo;
          oyv[m] = pix / Wo % Ho;
          nb[m] = pix / (Wo * Ho);
          c[m] = y + long(pix) * g.Cout + gi * cog + pn.n0;
        }
        int nseg = 0;
        for (int ky = 0; ky < g.KH; ++ky) {
          bool whole = merge;
          for (int m = 0; m < mrows && whole; ++m) {
            const int ix0 = oxv[m] * s - pd;
            whole = ix0 >= 0 && ix0 + g.KW <= g.W;
          }
          if (whole) {
            len[nseg] = g.KW * cig;
            for (int m = 0; m < mr; ++m) {
              const int iy = m < mrows ? oyv[m] * s - pd + ky : -1;
              a[nseg * mr + m] = iy >= 0 && iy < g.H
                                     ? x + ((long(nb[m]) * g.H + iy) * g.W + oxv[m] * s - pd) * g.Cin
                                     : z;
            }
            ++nseg;
            continue;
          }
          for (int kx = 0; kx < g.KW; ++kx, ++nseg) {
            len[nseg] = cig;
            for (int m = 0; m < mr; ++m) {
              const int iy = m < mrows ? oyv[m] * s - pd + ky : -1;
              const int ix = m < mrows ? oxv[m] * s - pd + kx : -1;
              a[nseg * mr + m] = iy >= 0 && iy < g.H && ix >= 0 && ix < g.W
                                     ? x + ((long(nb[m]) * g.H + iy) * g.W + ix) * g.Cin + gi * cig
                                     : z;
            }
          }
        }
        run_rows(pn, nseg, len.data(), a.data(), B.data + B.off[it % np], c, mrows, false);
      }
    }
  }
}

void conv2d_backward_data(const ConvGeom& g, const float* dy, const float* w, float* dx) {
  g.validate();
  if (g.depthwise()) return depthwise_backward_data(g, dy, w, dx);
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  if (is_pointwise(g)) return sgemm_nt(g.N * Ho * Wo, g.Cin, g.Cout, dy, g.Cout, w, g.Cout, dx, g.Cin, true);
  const int s = g.stride, pd = g.pad;
  const bool merge = g.groups == 1;
  const bool par = g.macs() > 2e5;
  const float* z = zeros(size_t(g.KW) * cog);
  for (int gi = 0; gi < g.groups; ++gi)
    for (int ry = 0; ry < s; ++ry)
      for (int rx = 0; rx < s; ++rx) {
        std::vector<int> kys, kxs;  // taps reaching pixels of this class; kxs descending
        for (int ky = 0; ky < g.KH; ++ky)
          if (((ry + pd - ky) % s + s) % s == 0) kys.push_back(ky);
        for (int kx = g.KW - 1; kx >= 0; --kx)
          if (((rx + pd - kx) % s + s) % s == 0) kxs.push_back(kx);
        const int Hc = ry < g.H ? (g.H - ry + s - 1) / s : 0, Wc = rx < g.W ? (g.W - rx + s - 1) / s : 0;
        const int Mc = g.N * Hc * Wc, nkx = int(kxs.size());
        if (kys.empty() || kxs.empty() || Mc == 0) continue;
        const int K = int(kys.size()) * nkx * cog;
        PackedB B = layout_panels(cig, K, thread_scratch(5));
        const int np = int(B.panels.size()), nblk = (Mc + kRowBlock - 1) / kRowBlock;
#pragma omp parallel for schedule(static) if (par && np > 1)
        for (int p = 0; p < np; ++p) {
          int j = 0;
          for (int ky : kys)
            for (int kx : kxs)
              pack_b(B.panels[p], cog, w + long(ky * g.KW + kx) * cig * g.Cout + gi * cog, 1, g.Cout,
                     B.data + B.off[p] + long(j++) * cog * B.panels[p].nr());
        }
#pragma omp parallel for schedule(dynamic, 1) if (par)
        for (int it = 0; it < nblk * np; ++it) {
          const Panel& pn = B.panels[it % np];
          const int mr = pn.mr(), blk = it / np;
          auto& a = tl_vec<std::vector<const float*>>(1);
          auto& len = tl_vec<std::vector<int>>(1);
          a.resize(kys.size() * nkx * mr);
          len.resize(kys.size() * nkx);
          float* c[kMaxMR];
          int nb[kMaxMR], iyv[kMaxMR], ixv[kMaxMR];
          const int mend = std::min(Mc, (blk + 1) * kRowBlock);
          for (int m0 = blk * kRowBlock; m0 < mend; m0 += mr) {
            const int mrows = std::min(mr, mend - m0);
            for (int m = 0; m < mrows; ++m) {
              const int q = m0 + m;
              ixv[m] = rx + s * (q % Wc);
              iyv[m] = ry + s * (q / Wc % Hc);
              nb[m] = q / (Wc * Hc);
              c[m] = dx + ((long(nb[m]) * g.H + iyv[m]) * g.W + ixv[m]) * g.Cin + gi * cig + pn.n0;
            }
            int nseg = 0;
            for (int ky : kys) {
              bool whole = merge;
              for (int m = 0; m < mrows && whole; ++m) {
                const int num = ixv[m] + pd - kxs[0];
                whole = num >= 0 && num / s + nkx <= Wo;
              }
              auto oy_of = [&](int m) {
                if (m >= mrows) return -1;
                const int num = iyv[m] + pd - ky;
                return num >= 0 && num / s < Ho ? num / s : -1;
              };
              if (whole) {
                len[nseg] = nkx * cog;
                for (int m = 0; m < mr; ++m) {
                  const int oy = oy_of(m);
                  a[nseg * mr + m] =
                      oy >= 0 ? dy + ((long(nb[m]) * Ho + oy) * Wo + (ixv[m] + pd - kxs[0]) / s) * g.Cout : z;
                }
                ++nseg;
                continue;
              }
              for (int kx : kxs) {
                len[nseg] = cog;
                for (int m = 0; m < mr; ++m) {
                  const int oy = oy_of(m);
                  const int num = m < mrows ? ixv[m] + pd - kx : -1;
                  a[nseg * mr + m] = oy >= 0 && num >= 0 && num / s < Wo
                                         ? dy + ((long(nb[m]) * Ho + oy) * Wo + num / s) * g.Cout + gi * cog
                                         : z;
                }
                ++nseg;
              }
            }
            run_rows(pn, nseg, len.data(), a.data(), B.data + B.off[it % np], c, mrows, true);
          }
        }
      }
}

void conv2d_backward_weights(const ConvGeom& g, const float* x, const float* dy, float* dw) {
  g.validate();
  if (g.depthwise()) return depthwise_backward_weights(g, x, dy, dw);
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  const int s = g.stride, pd = g.pad;
  const long P = long(g.N) * Ho * Wo;
  const int Mw = g.KH * g.KW * cig;  // rows (ky, kx, ci) of the weight gradient of one group
  const long wg = long(Mw) * cog;
  long nc = std::min<long>((P + kMinChunk - 1) / kMinChunk, kMaxChunks);
  nc = std::max<long>(1, std::min<long>(nc, kPartialBudget / wg));
  const long CH = (P + nc - 1) / nc;
  nc = (P + CH - 1) / CH;
  const std::vector<Panel> panels = make_panels(cog);
  float* part = thread_scratch(6).get(size_t(nc * wg));
  const bool par = g.macs() > 2e5;

  // Runs of consecutive rows of a row tile that are contiguous in the input: one kernel row of taps
  // (groups == 1) or one tap (groups > 1). A run starts at tap (ky, kx), channel ci.
  struct Run { int ky, kx, ci, count, dst; };

  const int nmb = (Mw + kPackRows - 1) / kPackRows;
  const int ngrp = (nmb + kPackGroup - 1) / kPackGroup;
  long btot = 0;
  for (const Panel& pn : panels) btot += long(kKBlock) * pn.nr();
  for (int gi = 0; gi < g.groups; ++gi) {
#pragma omp parallel for schedule(dynamic, 1) if (par)
    for (long it = 0; it < nc * ngrp; ++it) {
      const long ch = it / ngrp;
      const int mb0 = int(it % ngrp) * kPackGroup, mb1 = std::min(nmb, mb0 + kPackGroup);
      float* bp = thread_scratch(2).get(size_t(btot));
      float* ap = thread_scratch(3).get(size_t(kKBlock) * kPackRows);
      auto& base = tl_vec<std::vector<long>>(0);  // per pixel of the block: offset of its image
      auto& iy0 = tl_vec<std::vector<int>>(2);
      auto& ix0 = tl_vec<std::vector<int>>(3);
      base.resize(kKBlock);
      iy0.resize(kKBlock);
      ix0.resize(kKBlock);
      std::vector<Run> runs;
      const long pend = std::min(P, (ch + 1) * CH);
      for (long k0 = ch * CH; k0 < pend; k0 += kKBlock) {
        const int kc = int(std::min<long>(kKBlock, pend - k0));
        int ox = int(k0 % Wo), oy = int(k0 / Wo % Ho), n = int(k0 / (long(Wo) * Ho));
        for (int k = 0; k < kc; ++k) {
          iy0[k] = oy * s - pd;
          ix0[k] = ox * s - pd;
          base[k] = (long(n) * g.H * g.W) * g.Cin + gi * cig;
          if (++ox == Wo) {
            ox = 0;
            if (++oy == Ho) oy = 0, ++n;
          }
          const float* src = dy + (k0 + k) * g.Cout + gi * cog;
          float* d = bp;
          for (const Panel& pn : panels) {
            float* dd = d + long(k) * pn.nr();
            copy_floats(dd, src + pn.n0, pn.ncols);
            for (int j = pn.ncols; j < pn.nr(); ++j) dd[j] = 0.f;
            d += long(kKBlock) * pn.nr();
          }
        }
        for (int mb = mb0; mb < mb1; ++mb) {
          const int m0 = mb * kPackRows, mrows = std::min(kPackRows, Mw - m0);
          runs.clear();
          for (int m = 0; m < mrows;) {
            const int r = m0 + m, tap = r / cig, ci = r % cig;
            const int ky = tap / g.KW, kx = tap % g.KW;
            const int cnt = std::min(mrows - m, g.groups == 1 ? (g.KW - kx) * cig - ci : cig - ci);
            runs.push_back({ky, kx, ci, cnt, m});
            m += cnt;
          }
          for (int k = 0; k < kc; ++k) {
            float* d = ap + long(k) * kPackRows;
            for (int m = mrows; m < kPackRows; ++m) d[m] = 0.f;
            for (const Run& u : runs) {
              const int iy = iy0[k] + u.ky;
              float* dd = d + u.dst;
              if (iy < 0 || iy >= g.H) {
                for (int j = 0; j < u.count; ++j) dd[j] = 0.f;
                continue;
              }
              const int ixa = ix0[k] + u.kx, ixb = ix0[k] + u.kx + (u.ci + u.count - 1) / cig;
              const float* src = x + base[k] + (long(iy) * g.W + ixa) * g.Cin + u.ci;
              if (ixa >= 0 && ixb < g.W) {
                copy_floats(dd, src, u.count);
              } else {
                for (int j = 0; j < u.count; ++j) {
                  const int ix = ixa + (u.ci + j) / cig;
                  dd[j] = ix >= 0 && ix < g.W ? src[j] : 0.f;
                }
              }
            }
          }
          const float* b = bp;
          for (const Panel& pn : panels) {
            const int mr = pn.mr();
            for (int t = 0; t < mrows; t += mr) {
              const int tr = std::min(mr, mrows - t);
              float* c[kMaxMR];
              for (int m = 0; m < tr; ++m) c[m] = part + ch * wg + long(m0 + t + m) * cog + pn.n0;
              run_packed(pn, kc, ap + t, kPackRows, b, c, tr, k0 != ch * CH);
            }
            b += long(kKBlock) * pn.nr();
          }
        }
      }
    }
    // dw += part[0] + part[1] + ... in chunk order, element by element (contiguous streams).
    constexpr int kRows = 16;
#pragma omp parallel for schedule(static) if (par)
    for (int m0 = 0; m0 < Mw; m0 += kRows) {
      const int m1 = std::min(Mw, m0 + kRows);
      float* acc = part + long(m0) * cog;
      const long cnt = long(m1 - m0) * cog;
      for (long ch = 1; ch < nc; ++ch) {
        const float* q = part + ch * wg + long(m0) * cog;
        for (long i = 0; i < cnt; ++i) acc[i] += q[i];
      }
      for (int m = m0; m < m1; ++m) {
        float* d = dw + long(m) * g.Cout + gi * cog;
        const float* a = part + long(m) * cog;
        for (int co = 0; co < cog; ++co) d[co] += a[co];
      }
    }
  }
}

}  // namespace mondi::kernels
