#include "train/eval/evaluate_model.h"

#include <cstring>
#include <stdexcept>
#include <string>

#include "engine/process_group.h"

#include "train/data/batch_loader.h"

namespace mondi::eval {

namespace {

template <class T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}
template <class T>
T get(const std::string& in, std::size_t& at) {
  if (at + sizeof(T) > in.size()) throw std::logic_error("evaluate_model: short message from a rank");
  T v;
  std::memcpy(&v, in.data() + at, sizeof v);
  at += sizeof v;
  return v;
}

}  // namespace

ModelEvaluation evaluate_model(const model::DepthNet& net, const data::Dataset& ds, EvalRange range,
                               bool keep_predictions, const std::function<void(int64_t, int64_t)>& on_image) {
  if (!ds.has_ground_truth()) throw std::invalid_argument("evaluation needs a ground-truth list (--ground_truth_path)");
  const ProcessGroup& pg = ProcessGroup::world();
  const SampleRange mine = rank_slice(ds.size(), pg.size(), pg.rank());
  ModelEvaluation r;
  NoGrad ng;
  for (int64_t i = mine.lo; i < mine.hi; ++i) {
    data::Sample s = ds.load(i);
    data::Batch b = data::collate({s});
    Var d = net.forward(constant(b.image), constant(b.sparse_depth), constant(b.validity), b.K);
    Tensor pred = d.value().reshape({s.height(), s.width()});
    r.per_image.push_back(evaluate_depth(pred, s.ground_truth, range));
    r.per_image_input.push_back(evaluate_depth(pred, s.sparse_depth, range));
    if (keep_predictions) r.predictions.push_back(pred.clone());
    if (on_image) on_image(i + 1 - mine.lo, mine.size());
  }
  if (pg.distributed()) {
    std::string metrics, preds;
    for (std::size_t i = 0; i < r.per_image.size(); ++i)
      for (const DepthMetrics* m : {&r.per_image[i], &r.per_image_input[i]}) {
        put(metrics, m->mae), put(metrics, m->rmse), put(metrics, m->imae), put(metrics, m->irmse);
        put(metrics, m->n_pixels), put(metrics, m->n_nonpositive);
      }
    for (const Tensor& p64 : r.predictions) {
      const Tensor p = p64.to(DType::F32);
      put(preds, p.dim(0)), put(preds, p.dim(1));
      preds.append(static_cast<const char*>(p.raw()), std::size_t(p.numel()) * sizeof(float));
    }
    r.per_image.clear();
    r.per_image_input.clear();
    for (const std::string& part : pg.all_gather(metrics))
      for (std::size_t at = 0; at < part.size();)
        for (std::vector<DepthMetrics>* to : {&r.per_image, &r.per_image_input}) {
          DepthMetrics m;
          m.mae = get<double>(part, at), m.rmse = get<double>(part, at), m.imae = get<double>(part, at);
          m.irmse = get<double>(part, at), m.n_pixels = get<int64_t>(part, at), m.n_nonpositive = get<int64_t>(part, at);
          to->push_back(m);
        }
    if (keep_predictions) {
      r.predictions.clear();
      for (const std::string& part : pg.gather(preds))
        for (std::size_t at = 0; at < part.size();) {
          const int64_t H = get<int64_t>(part, at), W = get<int64_t>(part, at);
          if (H <= 0 || W <= 0 || at + std::size_t(H * W) * sizeof(float) > part.size())
            throw std::logic_error("evaluate_model: bad prediction message from a rank");
          Tensor p = Tensor::empty({H, W});
          std::memcpy(p.raw(), part.data() + at, std::size_t(H * W) * sizeof(float));
          at += std::size_t(H * W) * sizeof(float);
          r.predictions.push_back(p);
        }
    }
  }
  r.summary = summarize(r.per_image);
  r.summary_input = summarize(r.per_image_input);
  return r;
}

}  // namespace mondi::eval
