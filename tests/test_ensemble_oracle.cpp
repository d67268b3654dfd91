// Teacher selection, the monitor and the loss composition against the released reference code:
// tests/fixtures/ensemble holds what MonitoredDistillationModel.compute_loss of alexklwong/mondi-python
// (and the loss_utils helpers it calls) computed, in float64, on small float32 inputs
// (tools/golden_ensemble.py; the cases and files are listed in tests/fixtures/ensemble/README.md).
// Our side runs train::select_teachers, train::view_residual and train::compute_loss in float32 with the
// configuration of each case read from cases.txt.
//
// Tolerances. Inputs are the same float32 numbers on both sides, so what our float32 arithmetic does not
// touch must agree exactly: the winning teacher, the distilled depth (a teacher's value or the sparse
// depth), E = 0.05 in the warm-up, Q = 0 where d̄ = 0. β is computed in double on both sides (1e-12
// relative). The SSIM residuals P go through a warp, 3×3 box sums and a quotient in float32: 3e-5
// absolute, 1e-5 of their [0, 3] range. E = β·P: β_max times that. Q = exp(−λE): λ times E's bound plus
// two float32 ulps of 1; 1 − Q is formed from Q ≈ 1 in float32 and carries the same absolute error.
// Loss terms, on the reference's d̄, Q and 1 − Q: 1e-5 relative (float32 warps, SSIM and means). Fed by our
// own selection, the (1 − Q)-weighted ones (ℓ_co, ℓ_st, ℓ_sm) may in addition be off by 1 − Q's absolute
// error times 3, a bound of their per-pixel factor (C, S ≤ 3; |∂d̂| < 3 m here).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "engine/npy.h"
#include "train/ensemble.h"
#include "train/losses.h"
#include "train/reconstruction.h"

using namespace mondi;
using namespace mondi::train;

namespace {

const std::string kDir = std::string(MONDI_SOURCE_DIR) + "/tests/fixtures/ensemble/";

struct Case {
  std::string name, method;
  bool stereo = false, temporal_loss = false, temporal_select = false;
  int M = 0;
  double alpha = 0, lambda = 0, w_md = 0, w_co = 0, w_st = 0, w_sm = 0, w_sz = 0, w_stereo = 0, w_mono = 0;
  std::vector<std::string> loss_funcs;
  std::string inputs;
};

std::vector<Case> read_cases() {
  std::ifstream f(kDir + "cases.txt");
  REQUIRE(f.good());
  std::vector<Case> out;
  for (std::string line; std::getline(f, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    Case c;
    std::string funcs;
    s >> c.name >> c.method >> c.stereo >> c.temporal_loss >> c.temporal_select >> c.M >> c.alpha >> c.lambda >>
        c.w_md >> c.w_co >> c.w_st >> c.w_sm >> c.w_sz >> c.w_stereo >> c.w_mono >> funcs >> c.inputs;
    REQUIRE_MESSAGE(!s.fail(), "cases.txt: " << line);
    std::istringstream fs(funcs);
    for (std::string fn; std::getline(fs, fn, ',');) c.loss_funcs.push_back(fn);
    out.push_back(c);
  }
  REQUIRE(out.size() >= 10);
  return out;
}

Tensor fixture(const std::string& name, DType dt = DType::F32) { return load_npy(kDir + name + ".npy", dt); }

// Slice k of a stacked fixture [K][N][H][W][C] as its own tensor.
Tensor part(const Tensor& stacked, int64_t k) {
  Shape s(stacked.shape().begin() + 1, stacked.shape().end());
  const int64_t n = stacked.numel() / stacked.dim(0);
  return stacked.slice_view(k * n, s).clone();
}

// max_p |a − b| / (abs_tol + rel_tol·|b|) ≤ 1 is the pass condition; returns that ratio and the max |a − b|.
struct Diff {
  double worst_ratio = 0, max_abs = 0, max_rel = 0;
};
Diff compare(const Tensor& ours, const Tensor& ref, double abs_tol, double rel_tol) {
  REQUIRE(ours.numel() == ref.numel());
  const auto a = ours.to_vector(), b = ref.to_vector();
  Diff d;
  for (size_t i = 0; i < a.size(); ++i) {
    const double e = std::fabs(a[i] - b[i]);
    d.max_abs = std::max(d.max_abs, e);
    if (b[i] != 0) d.max_rel = std::max(d.max_rel, e / std::fabs(b[i]));
    d.worst_ratio = std::max(d.worst_ratio, e / (abs_tol + rel_tol * std::fabs(b[i])));
  }
  return d;
}

#define CHECK_CLOSE(what, ours, ref, abs_tol, rel_tol)                                                       \
  do {                                                                                                     \
    const Diff d_ = compare(ours, ref, abs_tol, rel_tol);                                                  \
    MESSAGE(c.name << " " << what << ": max abs " << d_.max_abs << ", max rel " << d_.max_rel);            \
    CHECK_MESSAGE(d_.worst_ratio <= 1.0, what << ": max abs " << d_.max_abs << ", max rel " << d_.max_rel); \
  } while (0)

constexpr double kResidualAbs = 3e-5;  // SSIM residual P, 1e-5 of its [0, 3] range
constexpr double kUlp1 = 0x1p-23;      // float32 ulp of 1
constexpr double kLossRel = 1e-5;

// Bounds on E and on Q (and 1 − Q) of a case, from its reference β.
double error_tol(const std::vector<double>& beta) {
  return kResidualAbs * (beta.empty() ? 0.0 : *std::max_element(beta.begin(), beta.end()));
}
double monitor_tol(double lambda, double e_tol) { return lambda * e_tol + 2 * kUlp1; }

struct Inputs {
  Tensor image0, image1, image2, image3, K, pose01, pose02, fb, fb_product, student, sparse, validity;
  std::vector<Tensor> teachers;
};

Inputs load_inputs(const Case& c) {
  Inputs in;
  in.image0 = fixture("input_image0");
  in.image1 = fixture("input_image1");
  in.image2 = fixture("input_image2");
  in.image3 = fixture("input_image3");
  in.K = fixture("input_K");
  in.pose01 = fixture("input_pose01");
  in.pose02 = fixture("input_pose02");
  in.fb = fixture("input_fb");
  in.student = fixture("input_student");
  const int64_t N = in.image0.dim(0);
  in.fb_product = Tensor::empty({N});
  for (int64_t n = 0; n < N; ++n)  // f·B in float32, as the reference and the trainer form it
    in.fb_product.data<float>()[n] = in.fb.data<float>()[2 * n] * in.fb.data<float>()[2 * n + 1];
  const std::string p = c.inputs == "plain" ? "input" : c.name;
  const Tensor t = fixture(p + "_teachers");
  REQUIRE(t.dim(0) >= c.M);
  for (int i = 0; i < c.M; ++i) in.teachers.push_back(part(t, i));
  in.sparse = fixture(p + "_sparse");
  in.validity = fixture(p + "_validity");
  return in;
}

// The views that take part in the selection, in the reference's order: stereo, t−1, t+1.
std::vector<EnsembleView> selection_views(const Case& c, const Inputs& in) {
  std::vector<EnsembleView> views;
  if (c.stereo) {
    EnsembleView v;
    v.kind = EnsembleView::Kind::Stereo;
    v.image = in.image3;
    v.fb = in.fb_product;
    views.push_back(v);
  }
  if (c.temporal_select)
    for (auto [img, pose] : {std::pair{&in.image1, &in.pose01}, std::pair{&in.image2, &in.pose02}}) {
      EnsembleView v;
      v.image = *img;
      v.pose = *pose;
      views.push_back(v);
    }
  return views;
}

EnsembleConfig config(const Case& c) {
  EnsembleConfig cfg;  // defaults: overwrite δ = 0.3 m (selecting methods only), 3×3 dilation, view min,
                       // Σ_ch clamp((1 − SSIM)/2), relative deviation on the dilated map, no target cap
  cfg.method = parse_ensemble_method(c.method);
  cfg.alpha = c.alpha;
  cfg.lambda = c.lambda;
  return cfg;
}

EnsembleResult run_selection(const Case& c, const Inputs& in, const EnsembleConfig& cfg) {
  const std::vector<EnsembleView> views = selection_views(c, in);
  if (c.temporal_select || c.stereo || c.method != "mondi")
    return select_teachers(cfg, in.image0, in.teachers, views, in.K, in.sparse, in.validity, 1, 0);
  // Warm-up: the reference drew one teacher with Python's random; use the draw key whose teacher is the same.
  const int drawn = int(fixture(c.name + "_warmup_teacher").to_vector()[0]);
  for (uint64_t key = 0; key < 1000; ++key) {
    EnsembleResult r = select_teachers(cfg, in.image0, in.teachers, views, in.K, in.sparse, in.validity, 1, key);
    if (r.winner[0] == drawn) return r;
  }
  FAIL("no warm-up draw picks teacher " << drawn);
  return {};
}

Tensor winners_tensor(const EnsembleResult& r, const Shape& s) {
  Tensor t = Tensor::empty(s);
  for (size_t p = 0; p < r.winner.size(); ++p) t.data<float>()[p] = float(r.winner[p]);
  return t;
}

// Selection and monitor of one case against the reference; `label` names our method when it is not the case's.
void check_selection(const Case& c, const Inputs& in, const EnsembleConfig& cfg, const std::string& label) {
  CAPTURE(label);
  const std::string& n = c.name;
  const Shape map{in.image0.dim(0), in.image0.dim(1), in.image0.dim(2), 1};
  const EnsembleResult r = run_selection(c, in, cfg);
  const bool selects = c.method == "mondi";
  double e_tol = 0;  // E: exact in the warm-up and for the baselines (no E)
  CHECK(r.warmup == (selects && !c.stereo && !c.temporal_select));

  if (selects && !r.warmup) {
    // P_{i,τ} per view and teacher.
    const Tensor P = fixture(n + "_view_residual");  // [V][M][N][H][W][1]
    const std::vector<EnsembleView> views = selection_views(c, in);
    REQUIRE(P.dim(0) == int64_t(views.size()));
    REQUIRE(P.dim(1) == c.M);
    Diff worst;
    for (size_t v = 0; v < views.size(); ++v) {
      const Tensor Pv = part(P, int64_t(v));
      for (int i = 0; i < c.M; ++i) {
        CAPTURE(v);
        CAPTURE(i);
        const Diff d = compare(view_residual(in.image0, in.teachers[size_t(i)], views[v], in.K, cfg.score),
                               part(Pv, i), kResidualAbs, 0);
        CHECK_MESSAGE(d.worst_ratio <= 1.0, "P view " << v << " teacher " << i << ": max abs " << d.max_abs);
        worst.max_abs = std::max(worst.max_abs, d.max_abs);
        worst.max_rel = std::max(worst.max_rel, d.max_rel);
      }
    }
    MESSAGE(n << " P (all views and teachers): max abs " << worst.max_abs << ", max rel " << worst.max_rel);
    // β per image and teacher ([N][M], double on both sides).
    const Tensor beta = fixture(n + "_beta", DType::F64);
    CHECK_CLOSE("beta", Tensor::from({beta.dim(0), beta.dim(1)}, r.beta), beta, 1e-300, 1e-12);
    // The winner, exactly; where the reference's two smallest E_i are closer than the fixture's near-tie
    // bound (never equal), either of them may win.
    const auto win_ref = fixture(n + "_winner").to_vector();
    const auto near = fixture(n + "_near_tie").to_vector();
    int64_t differ = 0, n_near = 0;
    for (size_t p = 0; p < win_ref.size(); ++p) {
      n_near += near[p] != 0;
      if (r.winner[p] != int(win_ref[p]) && near[p] == 0) ++differ;
    }
    MESSAGE(n << " winners: " << differ << " differ outside " << n_near << " documented near ties");
    CHECK(differ == 0);
    e_tol = error_tol(beta.to_vector());
    CHECK_CLOSE("E", r.error, fixture(n + "_error"), e_tol, 0);
  } else if (selects) {
    CHECK_CLOSE("E (warm-up)", r.error, fixture(n + "_error"), 0, 0);
    CHECK_CLOSE("winner (warm-up)", winners_tensor(r, map),
                Tensor::full(map, fixture(n + "_warmup_teacher").to_vector()[0]), 0, 0);
  }
  if (selects) {
    // d̄ before the overwrite: the winners' values (δ = 0 turns the overwrite off on our side).
    EnsembleConfig no_over = cfg;
    no_over.overwrite_delta = 0;
    CHECK_CLOSE("distilled before overwrite", run_selection(c, in, no_over).distilled,
                fixture(n + "_distilled_pre_overwrite"), 0, 0);
  }
  // d̄ after the 0.3 m overwrite: a teacher's value (or the mean / median of them) or z.
  CHECK_CLOSE("distilled", r.distilled, fixture(n + "_distilled"), 0, c.method == "mean" ? 1e-7 : 0);
  CHECK_CLOSE("Q", r.monitor, fixture(n + "_monitor"), monitor_tol(c.lambda, e_tol), 0);
  CHECK_CLOSE("1 - Q", r.unsup_weight, fixture(n + "_unsup_weight"), monitor_tol(c.lambda, e_tol), 0);
}

// ℓ_md, ℓ_co, ℓ_st, ℓ_sm, ℓ_sz and the total for each ℓ_md function of the case, given d̄, Q and 1 − Q;
// `unsup_abs` is the absolute error allowed in the (1 − Q)-weighted terms.
void check_loss(const Case& c, const Inputs& in, const EnsembleResult& ens, double unsup_abs, const std::string& what) {
  CAPTURE(what);
  const Tensor ref = fixture(c.name + "_loss", DType::F64);  // [funcs][md, co, st, sm, sz, total]
  REQUIRE(ref.dim(0) == int64_t(c.loss_funcs.size()));
  const Var depth = constant(in.student);
  std::vector<Reconstruction> recon;
  if (c.temporal_loss) {
    recon.push_back({reconstruct_temporal(depth, in.image1, in.K, constant(in.pose01)), c.w_mono});
    recon.push_back({reconstruct_temporal(depth, in.image2, in.K, constant(in.pose02)), c.w_mono});
  }
  if (c.stereo) recon.push_back({reconstruct_stereo(depth, in.image3, in.fb), c.w_stereo});
  for (size_t k = 0; k < c.loss_funcs.size(); ++k) {
    CAPTURE(c.loss_funcs[k]);
    LossConfig cfg;
    cfg.w_ensemble_depth = c.w_md;
    cfg.w_color = c.w_co;
    cfg.w_structure = c.w_st;
    cfg.w_smoothness = c.w_sm;
    cfg.w_sparse_depth = c.w_sz;
    cfg.w_stereo = c.w_stereo;
    cfg.w_monocular = c.w_mono;
    cfg.distill = parse_distill_loss(c.loss_funcs[k]);
    const LossTerms t = compute_loss(cfg, depth, in.image0, recon, ens, in.sparse, in.validity, true);
    const auto r = ref.to_vector();
    const double* row = r.data() + 6 * k;
    const std::string names[6] = {"l_md", "l_co", "l_st", "l_sm", "l_sz", "total"};
    const double ours[6] = {t.md, t.co, t.st, t.sm, t.sz, t.total_value};
    const double abs_tol[6] = {1e-12, unsup_abs, unsup_abs, unsup_abs, 1e-12,
                               c.w_co * unsup_abs + c.w_st * unsup_abs + c.w_sm * unsup_abs + 1e-12};
    for (int j = 0; j < 6; ++j) {
      const double e = std::fabs(ours[j] - row[j]);
      MESSAGE(c.name << " " << what << " " << c.loss_funcs[k] << " " << names[j] << ": ours " << ours[j]
                     << ", reference " << row[j] << ", rel " << (row[j] != 0 ? e / std::fabs(row[j]) : e));
      CHECK_MESSAGE(e <= abs_tol[j] + kLossRel * std::fabs(row[j]), names[j]);
    }
  }
  clear_tape();
}

}  // namespace

TEST_CASE("teacher selection and the monitor match the released compute_loss") {
  for (const Case& c : read_cases()) {
    CAPTURE(c.name);
    const Inputs in = load_inputs(c);
    check_selection(c, in, config(c), c.method);
    if (c.name == "no_beta") {
      // The reference with α = 1e6 has β_i = 1 exactly: the selection without β.
      EnsembleConfig nb = config(c);
      nb.method = EnsembleMethod::MonDiNoBeta;
      check_selection(c, in, nb, "mondi_no_beta");
    }
  }
}

TEST_CASE("exact ties go to the lowest teacher index, as torch.min in the reference") {
  for (const Case& c : read_cases()) {
    if (c.name != "tie" && c.name != "alpha0") continue;
    CAPTURE(c.name);
    const Inputs in = load_inputs(c);
    const EnsembleResult r = run_selection(c, in, config(c));
    const auto win_ref = fixture(c.name + "_winner").to_vector();
    // tie: teacher 2 equals teacher 1, so 2 never wins; alpha0: every teacher ties and 0 wins everywhere.
    const int tied_winner = c.name == "tie" ? 1 : 0;
    int64_t differ = 0, n_two = 0, n_tied = 0;
    for (size_t p = 0; p < win_ref.size(); ++p) {
      differ += r.winner[p] != int(win_ref[p]);
      n_two += r.winner[p] == 2;
      n_tied += r.winner[p] == tied_winner;
    }
    CHECK(differ == 0);
    CHECK(n_two == 0);
    CHECK(n_tied > 0);
  }
}

TEST_CASE("the loss terms and their weighted total match the released compute_loss") {
  for (const Case& c : read_cases()) {
    CAPTURE(c.name);
    const Inputs in = load_inputs(c);
    // The composition alone, on the reference's d̄, Q and 1 − Q (stored as float32: 1e-5 relative covers it).
    EnsembleResult given;
    given.distilled = fixture(c.name + "_distilled");
    given.monitor = fixture(c.name + "_monitor");
    given.unsup_weight = fixture(c.name + "_unsup_weight");
    check_loss(c, in, given, 0, "reference d̄, Q");
    // End to end, as the trainer runs it: our selection feeds our loss. The (1 − Q)-weighted terms may be off
    // by 1 − Q's absolute error times their per-pixel factor (≤ 3).
    const bool selected = c.method == "mondi" && (c.stereo || c.temporal_select);
    const double e_tol = selected ? error_tol(fixture(c.name + "_beta", DType::F64).to_vector()) : 0;
    check_loss(c, in, run_selection(c, in, config(c)), c.lambda > 0 ? 3 * monitor_tol(c.lambda, e_tol) : 0,
               "our selection");
  }
}
