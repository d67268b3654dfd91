#include "engine/gradcheck.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "engine/rng.h"

namespace mondi {

Tensor random_tensor(const Shape& shape, uint64_t seed, double lo, double hi, DType dt) {
  Tensor t = Tensor::empty(shape, DType::F64);
  Rng rng(seed, stream_id("random_tensor"));
  double* p = t.data<double>();
  for (int64_t i = 0; i < t.numel(); ++i) p[i] = rng.uniform(uint64_t(i), lo, hi);
  return t.to(dt);
}

namespace {
// Σ r ⊙ f(inputs) in double.
double projected(const std::function<Var(const std::vector<Var>&)>& f, const std::vector<Var>& in, const Tensor& r) {
  NoGrad ng;
  Var y = f(in);
  check_same_shape(y.value(), r, "gradcheck projection");
  const double* py = y.value().data<double>();
  const double* pr = r.data<double>();
  double s = 0;
  for (int64_t i = 0; i < r.numel(); ++i) s += py[i] * pr[i];
  return s;
}
}  // namespace

GradcheckResult gradcheck(const std::function<Var(const std::vector<Var>&)>& f, const std::vector<Tensor>& inputs,
                          double h, int max_elements, uint64_t seed) {
  std::vector<Var> vars;
  for (auto& t : inputs) {
    if (t.dtype() != DType::F64) throw std::invalid_argument("gradcheck: inputs must be float64");
    vars.emplace_back(t.clone(), true);
  }
  clear_tape();
  Var y = f(vars);
  Tensor r = random_tensor(y.shape(), seed ^ 0x5eed, -1, 1);
  backward(y, r);
  std::vector<Tensor> analytic;
  for (auto& v : vars) analytic.push_back(v.has_grad() ? v.grad().clone() : Tensor::zeros(v.shape(), DType::F64));

  GradcheckResult res;
  // Accumulation: a second backward must add the same gradient again.
  {
    Var y2 = f(vars);
    backward(y2, r);
    for (size_t k = 0; k < vars.size(); ++k) {
      if (!vars[k].has_grad()) continue;
      const double* a = analytic[k].data<double>();
      const double* b = vars[k].grad().data<double>();
      for (int64_t i = 0; i < analytic[k].numel(); ++i)
        if (std::abs(b[i] - 2 * a[i]) > 1e-9 * std::max(1.0, std::abs(a[i]))) res.accumulates = false;
    }
  }

  double scale = 0;
  for (auto& a : analytic)
    for (double v : a.to_vector()) scale = std::max(scale, std::abs(v));
  for (size_t k = 0; k < vars.size(); ++k) {
    const int64_t n = vars[k].numel();
    std::vector<int64_t> idx;
    if (n <= max_elements) {
      for (int64_t i = 0; i < n; ++i) idx.push_back(i);
    } else {
      Rng pick(seed, stream_id("gradcheck-pick", k));
      for (int i = 0; i < max_elements; ++i) idx.push_back(int64_t(pick.below(uint64_t(i), uint64_t(n))));
    }
    for (int64_t i : idx) {
      double* p = vars[k].value().data<double>();
      const double orig = p[i];
      p[i] = orig + h;
      const double fp = projected(f, vars, r);
      p[i] = orig - h;
      const double fm = projected(f, vars, r);
      p[i] = orig;
      const double num = (fp - fm) / (2 * h);
      const double ana = analytic[k].data<double>()[i];
      const double abs_err = std::abs(ana - num);
      const double rel = abs_err / std::max({1e-3 * scale, std::abs(ana), std::abs(num), 1e-12});
      res.max_abs_err = std::max(res.max_abs_err, abs_err);
      if (rel > res.max_rel_err) {
        res.max_rel_err = rel;
        std::ostringstream os;
        os << "input " << k << " element " << i << ": analytic " << ana << " numeric " << num;
        res.worst = os.str();
      }
    }
  }
  clear_tape();
  return res;
}

}  // namespace mondi
