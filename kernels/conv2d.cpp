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
// 1×1 convolutions are plain GEMMs, or, with few output (forward, backward-weights) or input
// (backward-data) channels, the lane-packed products of conv2d_pointwise.h.
#include "kernels/conv2d.h"

#include "kernels/conv2d_pointwise.h"
#include "kernels/conv2d_tap_columns.h"
#include "kernels/conv2d_winograd.h"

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
constexpr int kPackGroup = 8;        // backward_weights: row blocks of kPackRows per work item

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

// Per-thread row-pointer and row-length lists, one per kernel that gathers rows in place.
enum class RowList : int { Forward, BackwardData, BackwardWeights, Count };
template <class V>
V& tl_vec(RowList list) {
  thread_local V v[int(RowList::Count)];
  return v[int(list)];
}

}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, float* y, const Epilogue& ep) {
  g.validate();
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  const int P = g.N * Ho * Wo;
  if (g.depthwise()) {
    depthwise_forward(g, x, w, y);
    return apply_epilogue(ep, y, long(P) * g.Cout);
  }
  if (is_pointwise(g)) {
    if (pointwise_narrow_fits(g.Cout)) return pointwise_narrow(P, g.Cout, g.Cin, x, g.Cin, w, g.Cout, 1, y, false, ep);
    return sgemm(P, g.Cout, g.Cin, x, g.Cin, w, g.Cout, y, g.Cout, false, ep);
  }
  if (use_tap_columns(g, g.Cout)) return conv2d_forward_tap_columns(g, x, w, y, ep);
  if (use_winograd(g, Pass::Forward)) return conv2d_forward_winograd(g, x, w, y, ep);
  const int K = g.KH * g.KW * cig, s = g.stride, pd = g.pad;
  const bool merge = g.groups == 1;
  const float* z = zeros(size_t(g.KW) * cig);
  PackedB B = layout_panels(cog, K, thread_scratch(ScratchSlot::ConvWeightPanels));
  const int np = int(B.panels.size()), nblk = (P + kRowBlock - 1) / kRowBlock;
  const bool par = g.macs() > 2e5;
  for (int gi = 0; gi < g.groups; ++gi) {
#pragma omp parallel for schedule(static) if (par && np > 1)
    for (int p = 0; p < np; ++p) pack_b(B.panels[p], K, w + gi * cog, g.Cout, 1, B.data + B.off[p]);
#pragma omp parallel for schedule(dynamic, 1) if (par)
    for (int it = 0; it < nblk * np; ++it) {
      const Panel& pn = B.panels[it % np];
      const int mr = pn.mr(), blk = it / np;
      auto& a = tl_vec<std::vector<const float*>>(RowList::Forward);
      auto& len = tl_vec<std::vector<int>>(RowList::Forward);
      a.resize(size_t(g.KH) * g.KW * mr);
      len.resize(size_t(g.KH) * g.KW);
      float* c[kMaxMR];
      int nb[kMaxMR], oyv[kMaxMR], oxv[kMaxMR];
      const int mend = std::min(P, (blk + 1) * kRowBlock);
      for (int m0 = blk * kRowBlock; m0 < mend; m0 += mr) {
        const int mrows = std::min(mr, mend - m0);
        for (int m = 0, ox = m0 % Wo, oy = m0 / Wo % Ho, n = m0 / (Wo * Ho); m < mrows; ++m) {
          oxv[m] = ox, oyv[m] = oy, nb[m] = n;
          c[m] = y + long(m0 + m) * g.Cout + gi * cog + pn.n0;
          if (++ox == Wo) {
            ox = 0;
            if (++oy == Ho) oy = 0, ++n;
          }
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
        run_rows(pn, nseg, len.data(), a.data(), B.data + B.off[it % np], c, mrows, false, ep);
      }
    }
  }
}

void conv2d_backward_data(const ConvGeom& g, const float* dy, const float* w, float* dx, bool accumulate) {
  g.validate();
  if (g.depthwise()) return depthwise_backward_data(g, dy, w, dx, accumulate);
  const int Ho = g.Ho(), Wo = g.Wo(), cig = g.cin_g(), cog = g.cout_g();
  if (is_pointwise(g)) {
    if (pointwise_narrow_fits(g.Cin))
      return pointwise_narrow(g.N * Ho * Wo, g.Cin, g.Cout, dy, g.Cout, w, 1, g.Cout, dx, accumulate);
    return sgemm_nt(g.N * Ho * Wo, g.Cin, g.Cout, dy, g.Cout, w, g.Cout, dx, g.Cin, accumulate);
  }
  if (use_tap_columns(g, g.Cin)) return conv2d_backward_data_tap_columns(g, dy, w, dx, accumulate);
  if (use_winograd(g, Pass::Data)) return conv2d_backward_data_winograd(g, dy, w, dx, accumulate);
  const int s = g.stride, pd = g.pad;
  const bool merge = g.groups == 1;
  const bool par = g.macs() > 2e5;
  const float* z = zeros(size_t(g.KW) * cog);
  // Every pixel of a stride-phase class with taps is written; a class without any (kernel smaller than
  // the stride) is not, so then dx is zeroed first and added into.
  if (!accumulate && (g.KH < s || g.KW < s)) {
    const long n = g.x_size();
#pragma omp parallel for schedule(static) if (par)
    for (long i = 0; i < n; ++i) dx[i] = 0.f;
    accumulate = true;
  }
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
        PackedB B = layout_panels(cig, K, thread_scratch(ScratchSlot::ConvWeightPanels));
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
          auto& a = tl_vec<std::vector<const float*>>(RowList::BackwardData);
          auto& len = tl_vec<std::vector<int>>(RowList::BackwardData);
          a.resize(kys.size() * nkx * mr);
          len.resize(kys.size() * nkx);
          float* c[kMaxMR];
          int nb[kMaxMR], iyv[kMaxMR], ixv[kMaxMR];
          const int mend = std::min(Mc, (blk + 1) * kRowBlock);
          for (int m0 = blk * kRowBlock; m0 < mend; m0 += mr) {
            const int mrows = std::min(mr, mend - m0);
            for (int m = 0, i = m0 % Wc, j = m0 / Wc % Hc, n = m0 / (Wc * Hc); m < mrows; ++m) {
              ixv[m] = rx + s * i, iyv[m] = ry + s * j, nb[m] = n;
              c[m] = dx + ((long(n) * g.H + iyv[m]) * g.W + ixv[m]) * g.Cin + gi * cig + pn.n0;
              if (++i == Wc) {
                i = 0;
                if (++j == Hc) j = 0, ++n;
              }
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
            run_rows(pn, nseg, len.data(), a.data(), B.data + B.off[it % np], c, mrows, accumulate);
          }
        }
      }
}

namespace {

// The rows (ky, kx, ci) × pixels matrix X of one group in backward_weights, packed by pixel blocks:
// X[(ky,kx,ci)][pixel (n,oy,ox)] = x[n, oy·s−p+ky, ox·s−p+kx, gi·cig + ci] (zero outside the image).
struct PatchPacker {
  const ConvGeom& g;
  const float* x;
  int gi, cig;
  // Per pixel of the current block: image offset and top-left input corner.
  std::vector<long> base;
  std::vector<int> iy0, ix0;
  // Runs of consecutive rows that are contiguous in the input: one kernel row of taps (groups == 1)
  // or one tap (groups > 1), starting at tap (ky, kx), channel ci, written at row offset dst.
  struct Run { int ky, kx, ci, count, dst; };
  std::vector<Run> runs;

  void set_pixels(long k0, int kc) {
    const int Ho = g.Ho(), Wo = g.Wo();
    base.resize(kc), iy0.resize(kc), ix0.resize(kc);
    int ox = int(k0 % Wo), oy = int(k0 / Wo % Ho), n = int(k0 / (long(Wo) * Ho));
    for (int k = 0; k < kc; ++k) {
      iy0[k] = oy * g.stride - g.pad;
      ix0[k] = ox * g.stride - g.pad;
      base[k] = long(n) * g.H * g.W * g.Cin + gi * cig;
      if (++ox == Wo) {
        ox = 0;
        if (++oy == Ho) oy = 0, ++n;
      }
    }
  }

  // dst[k·stride + j] = X[m0 + j][pixel k] for j < rows, zero for rows ≤ j < stride.
  void pack(int m0, int rows, float* dst, int stride) {
    runs.clear();
    for (int m = 0; m < rows;) {
      const int r = m0 + m, tap = r / cig, ci = r % cig;
      const int ky = tap / g.KW, kx = tap % g.KW;
      const int cnt = std::min(rows - m, g.groups == 1 ? (g.KW - kx) * cig - ci : cig - ci);
      runs.push_back({ky, kx, ci, cnt, m});
      m += cnt;
    }
    for (size_t k = 0; k < base.size(); ++k) {
      float* d = dst + long(k) * stride;
      for (int m = rows; m < stride; ++m) d[m] = 0.f;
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
  }
};

// dst[k·stride + j] = dy[pixel k0 + k, gi·cog + c0 + j] for j < cols, zero for cols ≤ j < stride.
void pack_dy(const ConvGeom& g, const float* dy, int gi, long k0, int kc, int c0, int cols, float* dst,
             int stride) {
  const float* src = dy + k0 * g.Cout + gi * g.cout_g() + c0;
  for (int k = 0; k < kc; ++k, src += g.Cout) {
    float* d = dst + long(k) * stride;
    copy_floats(d, src, cols);
    for (int j = cols; j < stride; ++j) d[j] = 0.f;
  }
}

// Shapes shared by the four ways conv2d_backward_weights runs its product (see there).
struct WgradPlan {
  const ConvGeom& g;
  int cig, cog;
  long P;         // output pixels = the reduction length
  int Mw;         // rows (ky, kx, ci) of the weight gradient of one group
  int row_len;    // entries (kx, ci) of one kernel row
  long wg;        // floats of one group's weight gradient = of one chunk's partial
  long nc, CH;    // pixel chunks and pixels per chunk
  bool narrow, inplace, transposed;  // narrow: pointwise with few output channels (conv2d_pointwise.h)
  // Normal: rows (ky,kx,ci), panels over co. Transposed: rows co, panels over (ky,kx,ci) (in place:
  // per kernel row, panel_ky[p] its row).
  std::vector<Panel> panels;
  std::vector<int> panel_ky;
  int np;
  long btot;      // floats of all packed B panels of one pixel block
  // Packed A: kPackRows rows per pixel (normal), the co of dy padded to one vector (transposed), or all
  // co of dy with room for one more tile (in place).
  int astride;
  int nmb;        // row blocks of kPackRows (normal; 1 otherwise)
  int ngrp;       // work items per chunk: groups of row blocks (normal) or of column panels (in place)
  // The partial weight gradients are [ch][co][(ky,kx,ci)] when transposed, else [ch][(ky,kx,ci)][co].

  explicit WgradPlan(const ConvGeom& geom) : g(geom) {
    cig = g.cin_g(), cog = g.cout_g();
    P = long(g.N) * g.Ho() * g.Wo();
    Mw = g.KH * g.KW * cig;
    row_len = g.KW * cig;
    wg = long(Mw) * cog;
    nc = std::min<long>((P + kMinChunk - 1) / kMinChunk, kMaxChunks);
    nc = std::max<long>(1, std::min<long>(nc, kPartialBudget / wg));
    CH = (P + nc - 1) / nc;
    nc = (P + CH - 1) / CH;
    narrow = is_pointwise(g) && pointwise_narrow_fits(cog);
    inplace = !narrow && g.groups == 1 && row_len > L;
    transposed = inplace || (!narrow && cog <= L && Mw > cog);
    if (inplace) {
      for (int ky = 0; ky < g.KH; ++ky)
        for (Panel pn : make_panels(row_len)) {
          pn.n0 += ky * row_len;
          panels.push_back(pn);
          panel_ky.push_back(ky);
        }
    } else {
      panels = make_panels(transposed ? Mw : cog);
    }
    np = int(panels.size());
    btot = 0;
    for (const Panel& pn : panels) btot += long(kKBlock) * pn.nr();
    astride = inplace ? cog + kMaxMR : transposed ? L : kPackRows;
    nmb = transposed ? 1 : (Mw + kPackRows - 1) / kPackRows;
    ngrp = narrow ? 1 : inplace ? (np + kPackGroup - 1) / kPackGroup : (nmb + kPackGroup - 1) / kPackGroup;
  }
  long chunk_begin(long ch) const { return ch * CH; }
  long chunk_end(long ch) const { return std::min(P, (ch + 1) * CH); }
  // body(k0, kc, acc) for the blocks [k0, k0 + kc) of at most kKBlock pixels of chunk ch; acc is false
  // for the first block, which starts the chunk's partial sum.
  template <class Body> void for_each_block(long ch, Body body) const {
    for (long k0 = chunk_begin(ch); k0 < chunk_end(ch); k0 += kKBlock)
      body(k0, int(std::min<long>(kKBlock, chunk_end(ch) - k0)), k0 != chunk_begin(ch));
  }
  // The same, with pk set to each block's pixels first.
  template <class Body> void for_each_block(long ch, PatchPacker& pk, Body body) const {
    for_each_block(ch, [&](long k0, int kc, bool acc) {
      pk.set_pixels(k0, kc);
      body(k0, kc, acc);
    });
  }
};

// In place (groups = 1): partᵀ[co][(ky,kx,ci)] of chunk ch over column panels [p0, p1). Every panel row
// of Xᵀ is read through a pointer into x (a zero-padded copy only where the row leaves the image).
void wgrad_in_place(const WgradPlan& pl, const float* x, const float* dy, long ch, int p0, int p1, float* part) {
  const ConvGeom& g = pl.g;
  const int cog = pl.cog, cig = pl.cig;
  float* ap = thread_scratch(ScratchSlot::WgradPackedA).get(size_t(kKBlock) * pl.astride);
  float* pad_rows = thread_scratch(ScratchSlot::WgradPadRows).get(size_t(pl.btot));
  auto& bptr = tl_vec<std::vector<const float*>>(RowList::BackwardWeights);
  bptr.resize(size_t(kKBlock) * pl.np);
  const float* x_end = x + g.x_size();
  const float* zero_row = zeros(size_t(kMaxNV) * L);
  PatchPacker pk{g, x, 0, cig, {}, {}, {}, {}};
  // The tiles of a panel read dy in place (a[k·cog + t + m]) when each is computed with exactly its own
  // rows (tile_height), and otherwise a copy padded to one more tile.
  auto exact = [cog](const Panel& pn) {
    for (int t = 0; t < cog; t += pn.mr())
      if (tile_height(pn, std::min(pn.mr(), cog - t)) != std::min(pn.mr(), cog - t)) return false;
    return true;
  };
  bool pack = false;
  for (int p = p0; p < p1; ++p) pack = pack || !exact(pl.panels[p]);
  pl.for_each_block(ch, pk, [&](long k0, int kc, bool acc) {
    if (pack) pack_dy(g, dy, 0, k0, kc, 0, cog, ap, pl.astride);
    float* pad = pad_rows;
    for (int p = p0; p < p1; ++p) {
      const Panel& pn = pl.panels[p];
      const int ky = pl.panel_ky[p], j0 = pn.n0 - ky * pl.row_len, nr = pn.nr();
      const int kx0 = j0 / cig, ci0 = j0 % cig, kx1 = (j0 + pn.ncols - 1) / cig;
      const float** b = bptr.data() + long(p) * kKBlock;
      for (int k = 0; k < kc; ++k) {
        const int iy = pk.iy0[k] + ky, ix0 = pk.ix0[k];
        if (iy < 0 || iy >= g.H) {
          b[k] = zero_row;
          continue;
        }
        const float* row = x + pk.base[k] + long(iy) * g.W * g.Cin;
        const float* src = row + long(ix0 + kx0) * g.Cin + ci0;
        if (ix0 + kx0 >= 0 && ix0 + kx1 < g.W && src + nr <= x_end) {
          b[k] = src;
          continue;
        }
        for (int j = 0; j < nr; ++j) {
          const int col = j0 + j, ix = ix0 + col / cig;
          pad[j] = j < pn.ncols && ix >= 0 && ix < g.W ? row[long(ix) * g.Cin + col % cig] : 0.f;
        }
        b[k] = pad;
        pad += nr;
      }
    }
    for (int p = p0; p < p1; ++p) {
      const Panel& pn = pl.panels[p];
      const int mr = pn.mr();
      const bool in_place = exact(pn);
      const float* a = in_place ? dy + k0 * cog : ap;
      const int as = in_place ? cog : pl.astride;
      for (int t = 0; t < cog; t += mr) {
        const int tr = std::min(mr, cog - t);
        float* c[kMaxMR];
        for (int m = 0; m < tr; ++m) c[m] = part + ch * pl.wg + long(t + m) * pl.Mw + pn.n0;
        run_packed_bptr(pn, kc, a + t, as, bptr.data() + long(p) * kKBlock, c, tr, acc);
      }
    }
  });
}

// part_ch[(m0 + m)·ld + n] (+)= Σ_k A[k][m]·B_p[k][n] for rows m < mrows of the packed A (stride
// pl.astride) against every packed B panel p of one pixel block, tile by tile (the transposed and normal
// products share it).
void multiply_panels(const WgradPlan& pl, int kc, const float* ap, const float* bp, int m0, int mrows, long ld,
                     float* part_ch, bool acc) {
  const float* bb = bp;
  for (const Panel& pn : pl.panels) {
    const int mr = pn.mr();
    for (int t = 0; t < mrows; t += mr) {
      const int tr = std::min(mr, mrows - t);
      float* c[kMaxMR];
      for (int m = 0; m < tr; ++m) c[m] = part_ch + long(m0 + t + m) * ld + pn.n0;
      run_packed(pn, kc, ap + t, pl.astride, bb, c, tr, acc);
    }
    bb += long(kKBlock) * pn.nr();
  }
}

// Transposed (few output channels): partᵀ[co][(ky,kx,ci)] of chunk ch, group gi, with Xᵀ packed so the
// wide dimension (ky,kx,ci) fills the vector registers.
void wgrad_transposed(const WgradPlan& pl, const float* x, const float* dy, int gi, long ch, float* part) {
  const ConvGeom& g = pl.g;
  float* bp = thread_scratch(ScratchSlot::WgradPackedB).get(size_t(pl.btot));
  float* ap = thread_scratch(ScratchSlot::WgradPackedA).get(size_t(kKBlock) * pl.astride + kMaxMR);
  PatchPacker pk{g, x, gi, pl.cig, {}, {}, {}, {}};
  pl.for_each_block(ch, pk, [&](long k0, int kc, bool acc) {
    float* b = bp;
    for (const Panel& pn : pl.panels) {
      pk.pack(pn.n0, pn.ncols, b, pn.nr());
      b += long(kKBlock) * pn.nr();
    }
    pack_dy(g, dy, gi, k0, kc, 0, pl.cog, ap, pl.astride);
    multiply_panels(pl, kc, ap, bp, 0, pl.cog, pl.Mw, part + ch * pl.wg, acc);
  });
}

// Normal: part[(ky,kx,ci)][co] of chunk ch, group gi, row blocks [mb0, mb1) of kPackRows rows of X.
void wgrad_normal(const WgradPlan& pl, const float* x, const float* dy, int gi, long ch, int mb0, int mb1,
                  float* part) {
  const ConvGeom& g = pl.g;
  float* bp = thread_scratch(ScratchSlot::WgradPackedB).get(size_t(pl.btot));
  float* ap = thread_scratch(ScratchSlot::WgradPackedA).get(size_t(kKBlock) * pl.astride + kMaxMR);
  PatchPacker pk{g, x, gi, pl.cig, {}, {}, {}, {}};
  pl.for_each_block(ch, pk, [&](long k0, int kc, bool acc) {
    float* b = bp;
    for (const Panel& pn : pl.panels) {
      pack_dy(g, dy, gi, k0, kc, pn.n0, pn.ncols, b, pn.nr());
      b += long(kKBlock) * pn.nr();
    }
    for (int mb = mb0; mb < mb1; ++mb) {
      const int m0 = mb * kPackRows, mrows = std::min(kPackRows, pl.Mw - m0);
      pk.pack(m0, mrows, ap, pl.astride);
      multiply_panels(pl, kc, ap, bp, m0, mrows, pl.cog, part + ch * pl.wg, acc);
    }
  });
}

// Pointwise with few output channels: part[ci][co] of chunk ch, block by block, with the lanes packed
// (conv2d_pointwise.h).
void wgrad_narrow(const WgradPlan& pl, const float* x, const float* dy, long ch, float* part) {
  const int Cin = pl.g.Cin, Cout = pl.g.Cout;
  pl.for_each_block(ch, [&](long k0, int kc, bool acc) {
    pointwise_narrow_wgrad(kc, Cin, Cout, x + k0 * Cin, Cin, dy + k0 * Cout, part + ch * pl.wg, acc);
  });
}

// dw (group gi) += part[0] + part[1] + ... in chunk order, element by element (contiguous streams);
// transposed partials are transposed back on the way.
void reduce_wgrad_partials(const WgradPlan& pl, int gi, float* part, float* dw, bool par) {
  const ConvGeom& g = pl.g;
  const int rows = pl.transposed ? pl.cog : pl.Mw, cols = pl.transposed ? pl.Mw : pl.cog;
  constexpr int kRows = 16;
#pragma omp parallel for schedule(static) if (par)
  for (int r0 = 0; r0 < rows; r0 += kRows) {
    const int r1 = std::min(rows, r0 + kRows);
    float* a = part + long(r0) * cols;
    const long cnt = long(r1 - r0) * cols;
    for (long ch = 1; ch < pl.nc; ++ch) {
      const float* q = part + ch * pl.wg + long(r0) * cols;
      for (long i = 0; i < cnt; ++i) a[i] += q[i];
    }
    if (!pl.transposed) {
      for (int m = r0; m < r1; ++m) {
        float* d = dw + long(m) * g.Cout + gi * pl.cog;
        const float* am = part + long(m) * pl.cog;
        for (int co = 0; co < pl.cog; ++co) d[co] += am[co];
      }
    }
  }
  if (pl.transposed) {
    // dw[m][gi·cog + co] += part[co][m] in blocks of kBm × kBc, so the lines (and pages) of part a block
    // reads are few and each is used whole; row by row, every m would touch cog pages of part.
    constexpr int kBm = 64, kBc = 16;
    const int nbm = (pl.Mw + kBm - 1) / kBm;
#pragma omp parallel for schedule(static) if (par)
    for (int bm = 0; bm < nbm; ++bm) {
      const int m0 = bm * kBm, m1 = std::min(pl.Mw, m0 + kBm);
      for (int c0 = 0; c0 < pl.cog; c0 += kBc) {
        const int c1 = std::min(pl.cog, c0 + kBc);
        for (int m = m0; m < m1; ++m) {
          float* d = dw + long(m) * g.Cout + gi * pl.cog;
          for (int co = c0; co < c1; ++co) d[co] += part[long(co) * pl.Mw + m];
        }
      }
    }
  }
}

}  // namespace

// dw[(ky,kx,ci)][co] += Σ_pixels X[(ky,kx,ci)][pixel] · dy[pixel][co], per group. Pixels are split into
// nc fixed chunks (by shape); chunk ch accumulates its own partial sum, and the partials are added in
// chunk order. Four ways to run the product, all with the same per-element sums (fma(a, b, c) is
// symmetric in a and b, and pixels are summed in the same order), hence the same bits:
//   - in place (groups = 1, kernel rows longer than one vector): dwᵀ = dyᵀ·Xᵀ with column panels of Xᵀ inside
//     one kernel row ky, where a pixel's entries (kx, ci) are contiguous in x; dy is read in place too,
//     unless a short last tile of output channels is computed with more rows than it has;
//   - transposed (few output channels, cog ≤ one vector): dwᵀ = dyᵀ·Xᵀ with Xᵀ packed;
//   - normal: dw = X·dy with X packed in blocks of kPackRows rows;
//   - pointwise with few output channels: the lane-packed products of conv2d_pointwise.h.
void conv2d_backward_weights(const ConvGeom& g, const float* x, const float* dy, float* dw) {
  g.validate();
  if (g.depthwise()) return depthwise_backward_weights(g, x, dy, dw);
  if (use_winograd(g, Pass::Weights)) return conv2d_backward_weights_winograd(g, x, dy, dw);
  const WgradPlan pl(g);
  float* part = thread_scratch(ScratchSlot::WgradPartials).get(size_t(pl.nc * pl.wg));  // [ch][rows][cols]
  const bool par = g.macs() > 2e5;
  for (int gi = 0; gi < g.groups; ++gi) {
#pragma omp parallel for schedule(dynamic, 1) if (par)
    for (long it = 0; it < pl.nc * pl.ngrp; ++it) {
      const long ch = it / pl.ngrp;
      const int grp = int(it % pl.ngrp);
      if (pl.narrow)
        wgrad_narrow(pl, x, dy, ch, part);
      else if (pl.inplace)
        wgrad_in_place(pl, x, dy, ch, grp * kPackGroup, std::min(pl.np, (grp + 1) * kPackGroup), part);
      else if (pl.transposed)
        wgrad_transposed(pl, x, dy, gi, ch, part);
      else
        wgrad_normal(pl, x, dy, gi, ch, grp * kPackGroup, std::min(pl.nmb, (grp + 1) * kPackGroup), part);
    }
    reduce_wgrad_partials(pl, gi, part, dw, par);
  }
}

}  // namespace mondi::kernels
