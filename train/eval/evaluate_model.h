#pragma once
// Runs a depth network over an evaluation dataset (single frames, batch 1, full resolution, no
// augmentation: image/255, raw sparse depth and validity, the provided K; docs/reference-behaviour.md §Validation) and scores every
// image with the protocol of §Evaluation. It also scores every prediction against the model's own input,
// the sparse points z (pixels with z > 0 inside the range, same four metrics): the input fit. It needs no
// ground truth, and a model that does not reproduce the depth it was given there is not anchored to it
// (docs/reference-behaviour.md §Evaluation).
#include <functional>
#include <vector>

#include "model/depth_net.h"
#include "train/data/dataset.h"
#include "train/eval/metrics.h"

namespace mondi::eval {

struct ModelEvaluation {
  std::vector<DepthMetrics> per_image;
  MetricSummary summary;
  std::vector<DepthMetrics> per_image_input;  // against z, per image (n_pixels = points counted)
  MetricSummary summary_input;
  std::vector<Tensor> predictions;  // [H][W] per image, when asked for
};

// `on_image(i, n)` is called after each image (progress). The dataset needs a ground-truth list.
// Launched on several processes (engine/process_group.h), each runs rank_slice(frames) of the images;
// every process gets the metrics and summaries in frame order, and rank 0 alone gets the predictions.
ModelEvaluation evaluate_model(const model::DepthNet& net, const data::Dataset& ds, EvalRange range,
                               bool keep_predictions = false,
                               const std::function<void(int64_t, int64_t)>& on_image = nullptr);

}  // namespace mondi::eval
