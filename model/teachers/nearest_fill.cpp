#include "model/teachers/nearest_fill.h"

#include <limits>
#include <stdexcept>

#include "model/teachers/teacher.h"

namespace mondi::teachers {

namespace {

constexpr int64_t kInf = std::numeric_limits<int64_t>::max() / 4;

// Lower envelope of parabolas f_q(x) = (x - q)² + g[q] over the columns q with finite g, evaluated
// at every x in [0, n). out_d[x] = min_q f_q(x), out_arg[x] = the minimising q.
// The intersection of the parabolas of q and r (q > r) is at s = (g[q] + q² - g[r] - r²) / (2(q - r));
// it is kept as an exact fraction num/den with den > 0.
void envelope_1d(const int64_t* g, int n, int64_t* out_d, int* out_arg, std::vector<int>& v,
                 std::vector<int64_t>& znum, std::vector<int64_t>& zden) {
  v.resize(n);
  znum.resize(n + 1);
  zden.resize(n + 1);
  int k = -1;
  auto inter = [&](int q, int r, int64_t& num, int64_t& den) {
    num = (g[q] + int64_t(q) * q) - (g[r] + int64_t(r) * r);
    den = 2 * int64_t(q - r);
  };
  for (int q = 0; q < n; ++q) {
    if (g[q] >= kInf) continue;
    if (k < 0) {
      k = 0;
      v[0] = q;
      continue;
    }
    int64_t num, den;
    inter(q, v[k], num, den);
    // Pop while the new intersection lies at or left of the start of the top parabola's region.
    while (k > 0 && num * zden[k] <= znum[k] * den) {
      --k;
      inter(q, v[k], num, den);
    }
    ++k;
    v[k] = q;
    znum[k] = num;
    zden[k] = den;
  }
  if (k < 0) {
    for (int x = 0; x < n; ++x) {
      out_d[x] = kInf;
      out_arg[x] = -1;
    }
    return;
  }
  int j = 0;
  for (int x = 0; x < n; ++x) {
    // Advance while the next region starts at or before x (ties go to the right parabola).
    while (j < k && znum[j + 1] <= int64_t(x) * zden[j + 1]) ++j;
    int64_t dx = x - v[j];
    out_d[x] = dx * dx + g[v[j]];
    out_arg[x] = v[j];
  }
}

}  // namespace

NearestLabels nearest_labels(const std::vector<uint8_t>& valid, int H, int W) {
  if (H <= 0 || W <= 0 || valid.size() != std::size_t(H) * W)
    throw std::invalid_argument("nearest_labels: mask size does not match " + std::to_string(H) + "x" +
                                std::to_string(W));
  NearestLabels r;
  r.dist2.assign(std::size_t(H) * W, kInf);
  r.label.assign(std::size_t(H) * W, -1);
  // Column pass: for each column, distance along y to the nearest valid pixel (upper one on ties)
  // and its row. Two sweeps (down, up).
  std::vector<int64_t> colg(std::size_t(H) * W, kInf);
  std::vector<int> colrow(std::size_t(H) * W, -1);
#pragma omp parallel for schedule(static)
  for (int x = 0; x < W; ++x) {
    int last = -1;
    for (int y = 0; y < H; ++y) {
      if (valid[std::size_t(y) * W + x]) last = y;
      colrow[std::size_t(y) * W + x] = last;
    }
    int next = -1;
    for (int y = H - 1; y >= 0; --y) {
      std::size_t i = std::size_t(y) * W + x;
      if (valid[i]) next = y;
      int up = colrow[i];
      int best = up;
      if (next >= 0 && (up < 0 || (next - y) < (y - up))) best = next;
      colrow[i] = best;
      if (best >= 0) colg[i] = int64_t(best - y) * (best - y);
    }
  }
  bool any = false;
  for (int x = 0; x < W && !any; ++x) any = colrow[std::size_t(H - 1) * W + x] >= 0;
  if (!any) throw std::invalid_argument("nearest_labels: the mask has no valid pixel");
  // Row pass: lower envelope over columns.
#pragma omp parallel
  {
    std::vector<int> v, arg(W);
    std::vector<int64_t> zn, zd, d(W);
#pragma omp for schedule(static)
    for (int y = 0; y < H; ++y) {
      const int64_t* g = colg.data() + std::size_t(y) * W;
      envelope_1d(g, W, d.data(), arg.data(), v, zn, zd);
      for (int x = 0; x < W; ++x) {
        std::size_t i = std::size_t(y) * W + x;
        int cx = arg[x];
        r.dist2[i] = d[x];
        r.label[i] = colrow[std::size_t(y) * W + cx] * W + cx;
      }
    }
  }
  return r;
}

Tensor nearest_fill(const Tensor& sparse, const Tensor& image, const Tensor& K) {
  check_teacher_inputs(sparse, image, K, "nearest_fill", false);
  const int H = int(sparse.dim(0)), W = int(sparse.dim(1));
  const float* z = sparse.data<float>();
  std::vector<uint8_t> valid(std::size_t(H) * W);
  for (std::size_t i = 0; i < valid.size(); ++i) valid[i] = z[i] > 0.f;
  NearestLabels nl = nearest_labels(valid, H, W);
  Tensor out = Tensor::empty({H, W});
  float* o = out.data<float>();
  for (std::size_t i = 0; i < valid.size(); ++i) o[i] = z[nl.label[i]];
  return out;
}

}  // namespace mondi::teachers
