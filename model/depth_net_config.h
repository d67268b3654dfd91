#pragma once
// Configuration of the KBNet-family depth network (docs/reference-behaviour.md §Network): sparse-to-dense pool, a
// 5-level encoder with calibrated-backprojection (KB) blocks, a 5-block "up" decoder and the output
// mapping depth = m / (sigmoid(o) + m/M).
//
// Level numbering is 1-based everywhere in this struct: encoder level l ∈ {1..5} produces the
// features at resolution 1/2^l (KB block "calibrated_backprojection<l>", or "conv<l>_image/_depth"
// when level l has no backprojection). The reference's `resolutions_backprojection = [0,1,2,3]`
// therefore reads {1,2,3,4} here, and its `resolutions_depthwise_separable = [4,5]` reads {4,5}.
#include <map>
#include <string>
#include <vector>

namespace mondi::model {

enum class Activation { LeakyReLU, ReLU, Linear };
const char* activation_name(Activation a);
Activation parse_activation(const std::string& s);  // "leaky_relu" | "relu" | "linear"

enum class Dataset { VOID, KITTI };
Dataset parse_dataset(const std::string& s);  // "void" | "kitti"

struct DepthNetConfig {
  std::string name = "student";

  // Sparse-to-dense pool (docs/reference-behaviour.md §S2D).
  std::vector<int> min_pool_sizes{15, 17, 19, 21, 23};
  std::vector<int> max_pool_sizes{27, 29};
  int s2d_filters = 8;
  int s2d_convs = 3;

  // Encoder (docs/reference-behaviour.md §Encoder); one entry per level 1..5.
  std::vector<int> image_filters{48, 96, 192, 384, 384};
  std::vector<int> depth_filters{16, 32, 64, 128, 128};
  std::vector<int> fused_filters{48, 96, 192, 384, 384};
  std::vector<int> convs_per_level{1, 1, 1, 2, 2};
  std::vector<int> backprojection_levels{1, 2, 3, 4};
  std::vector<int> depthwise_separable_levels{4, 5};

  // Decoder (docs/reference-behaviour.md §Decoder), one entry per block deconv4 .. deconv0.
  std::vector<int> decoder_filters{256, 128, 128, 64, 12};

  double min_depth = 0.1, max_depth = 8.0;
  Activation activation = Activation::LeakyReLU;
  double leaky_slope = 0.2;
  std::string initializer = "xavier_normal";  // "xavier_normal" | "kaiming_normal"

  // Intrinsics of the camera-coordinate maps at encoder levels ≥ 2 (0-based resolutions 1/2^l).
  // false (default): K scaled by (w_l/W, h_l/H) at every level, i.e. the geometry the KB layer is meant
  //   to use; this is what our own training uses, because a model trained with correct intrinsics
  //   transfers to any crop size.
  // true: the reference's closure bug (docs/reference-behaviour.md §Intrinsics): levels 1, 2 and 3 all use K scaled by (W₁/W, H₁/H).
  //   Needed for PyTorch parity and for weights imported from the reference (the importer sets it).
  bool reference_intrinsics_bug = false;

  bool uses_backprojection(int level) const;       // level 1..5
  bool uses_depthwise_separable(int level) const;  // level 1..5

  // Throws std::invalid_argument naming the offending key.
  void validate() const;

  // Flat key=value form (checkpoints, `mondi model-info`); from_kv accepts any subset of keys over
  // the defaults of `base` and rejects unknown keys.
  std::map<std::string, std::string> to_kv() const;
  static DepthNetConfig from_kv(const std::map<std::string, std::string>& kv, const DepthNetConfig& base);

  // The two networks of the paper with the dataset's pool sizes and depth range (docs/reference-behaviour.md §Network, §Parameters).
  // KBNet uses the same 7 pools as the student so the §Parameters count (6,957,780) holds; KBNet's own VOID
  // training used min {15,17,19} / max {23,27} (set min/max_pool_sizes for that).
  static DepthNetConfig student(Dataset d = Dataset::VOID);
  static DepthNetConfig kbnet(Dataset d = Dataset::VOID);
};

}  // namespace mondi::model
