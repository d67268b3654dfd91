#pragma once
// Training-time augmentations, exactly as docs/reference-behaviour.md §Augmentation describes them, in the
// reference's order:
//   1. KITTI left/right swap (p = 0.5, independent of the schedule): camera 1 becomes "0", then every
//      image and map is flipped horizontally; cx is NOT mirrored unless `mirror_cx` (reference bug).
//   2. Crop H×W: x0 ~ U{0..W_img−W}; with p = 0.30 y0 ~ U{0..H_img−H}, else y0 = ⌊(H_img−H)/2⌋;
//      the same window for every image and map; K: cx −= x0, cy −= y0.
//   3. Per-sample gate g = [U ≤ p_aug]; each photometric op fires when g and U ≤ 0.5, with one factor
//      f ~ U[lo, hi] per sample shared by all its views (t, t−δ, t+δ, stereo); images stay uint8-valued:
//        brightness  out = trunc(clamp(f·x, 0, 255))
//        contrast    out = trunc(clamp(f·x + (1−f)·m, 0, 255)),  m = mean over the view of the grey g
//        saturation  out = trunc(clamp(f·x + (1−f)·g, 0, 255)),  g = trunc(0.2989R + 0.587G + 0.114B)
//      (float32 arithmetic as torchvision on uint8 tensors).
//   4. Point removal when g and U ≤ 0.5: ρ ~ U[lo, hi] (VOID [0.60, 0.95], KITTI [0.20, 0.70]); from the
//      sparse depth and, independently (same ρ, own random subset), from the ground truth, ⌊ρ·n⌋ of
//      the n non-zero pixels are set to 0. The validity map is recomputed as 1[z > 0] unless
//      `stale_validity` (the reference keeps the pre-removal map).
// All randomness: Rng(seed, stream_id("augment…", epoch, sample index)), so a sample's augmentation
// depends only on (seed, epoch, index): reproducible, order-independent and resumable.
#include <array>
#include <cstdint>

#include "engine/rng.h"
#include "train/data/sample.h"

namespace mondi::data {

struct AugmentConfig {
  int crop_height = 0, crop_width = 0;  // 0 = no crop
  double vertical_random_crop_prob = 0.30;

  bool brightness = true, contrast = true, saturation = true;
  std::array<double, 2> brightness_range{0.8, 1.2}, contrast_range{0.8, 1.2}, saturation_range{0.8, 1.2};
  double photometric_op_prob = 0.5;

  bool remove_points = true;
  std::array<double, 2> remove_range{0.60, 0.95};
  double remove_prob = 0.5;
  bool remove_from_ground_truth = true;
  bool stale_validity = false;  // true = reference behaviour (validity not updated after removal)

  bool random_swap = false;  // KITTI only; needs a stereo dataset
  double swap_prob = 0.5;
  bool mirror_cx = false;  // true = cx -> W_img − 1 − cx on the swap flip (the reference does not)

  static AugmentConfig void_reference();   // 448×576 crop, removal [0.60, 0.95]
  static AugmentConfig kitti_reference();  // 320×768 crop, removal [0.20, 0.70], swap on
  static AugmentConfig none();             // everything off (validation)
};

// What was drawn for one sample (exposed for tests and logging).
struct AugmentDraws {
  bool swap = false;
  int64_t x0 = 0, y0 = 0;
  bool vertical_random = false;
  bool gate = false;
  bool brightness = false, contrast = false, saturation = false;
  float brightness_factor = 1, contrast_factor = 1, saturation_factor = 1;
  bool remove = false;
  float remove_fraction = 0;
};

class Augmenter {
 public:
  Augmenter(AugmentConfig config, uint64_t seed) : cfg_(config), seed_(seed) {}
  const AugmentConfig& config() const { return cfg_; }
  uint64_t seed() const { return seed_; }

  // Decided before loading: load the sample with stream = swap ? 1 : 0.
  bool swap(int epoch, int64_t index) const;
  // All draws for a sample whose full (pre-crop) size is H_img × W_img.
  AugmentDraws draws(int epoch, int64_t index, int64_t H_img, int64_t W_img, double p_aug) const;
  // Applies steps 1–4 in place. `s.stream` must match swap(epoch, index). Returns the draws.
  AugmentDraws apply(Sample& s, int epoch, int64_t index, double p_aug) const;

 private:
  Rng rng(int epoch, int64_t index, const char* purpose) const;
  AugmentConfig cfg_;
  uint64_t seed_;
};

// The individual operations (used by Augmenter::apply; exposed for tests and tools).
void flip_horizontal(Sample& s, bool mirror_cx);
void crop_sample(Sample& s, int64_t y0, int64_t x0, int64_t H, int64_t W);
void adjust_brightness(Tensor& image, float f);  // [H][W][3], uint8-valued floats
void adjust_contrast(Tensor& image, float f);
void adjust_saturation(Tensor& image, float f);
// Sets ⌊ρ·n⌋ randomly chosen non-zero pixels of `map` to 0 (a uniform random subset drawn with
// `rng`, counters 0…); returns the number removed.
int64_t remove_random_points(Tensor& map, float fraction, const Rng& rng);

}  // namespace mondi::data
