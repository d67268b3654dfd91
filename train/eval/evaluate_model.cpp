#include "train/eval/evaluate_model.h"

#include <stdexcept>

#include "train/data/batch_loader.h"

namespace mondi::eval {

ModelEvaluation evaluate_model(const model::DepthNet& net, const data::Dataset& ds, EvalRange range,
                               bool keep_predictions, const std::function<void(int64_t, int64_t)>& on_image) {
  if (!ds.has_ground_truth()) throw std::invalid_argument("evaluation needs a ground-truth list (--ground_truth_path)");
  ModelEvaluation r;
  NoGrad ng;
  for (int64_t i = 0; i < ds.size(); ++i) {
    data::Sample s = ds.load(i);
    data::Batch b = data::collate({s});
    Var d = net.forward(constant(b.image), constant(b.sparse_depth), constant(b.validity), b.K);
    Tensor pred = d.value().reshape({s.height(), s.width()});
    r.per_image.push_back(evaluate_depth(pred, s.ground_truth, range));
    if (keep_predictions) r.predictions.push_back(pred.clone());
    if (on_image) on_image(i + 1, ds.size());
  }
  r.summary = summarize(r.per_image);
  return r;
}

}  // namespace mondi::eval
