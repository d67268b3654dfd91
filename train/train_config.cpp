#include "train/train_config.h"

namespace mondi::train {

TrainConfig reference_train_config(model::Dataset dataset, bool kbnet, bool paper_variants) {
  const bool kitti = dataset == model::Dataset::KITTI;
  const bool paper = paper_variants;
  TrainConfig c;
  c.depth_net = kbnet ? model::DepthNetConfig::kbnet(dataset) : model::DepthNetConfig::student(dataset);
  c.augment = kitti ? data::AugmentConfig::kitti_reference() : data::AugmentConfig::void_reference();
  c.eval_range = kitti ? eval::kKittiRange : eval::kVoidRange;
  c.ensemble.alpha = kitti ? 0.001 : paper ? 0.1 : 1.0;
  c.loss.w_smoothness = paper ? 0.1 : 0.0;
  c.ensemble.combine = paper ? ViewCombine::Mean : ViewCombine::Min;
  c.ensemble.score = paper ? kernels::SsimScore::PaperOneMinusMean : kernels::SsimScore::ReferenceClampedSum;
  c.loss.score = c.ensemble.score;
  c.ensemble.deviation = paper ? SparseDeviation::AbsoluteWindow : SparseDeviation::RelativeDilated;
  c.loss.norm = paper ? DistillNorm::AllPixels : DistillNorm::PerImageSumQ;
  return c;
}

}  // namespace mondi::train
