#include "train/data/augment.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace mondi::data {
namespace {

// Slots (counter values) of the per-sample scalar stream.
enum Slot : uint64_t {
  kSwap, kCropX, kCropVertical, kCropY, kGate, kBrightFire, kBrightFactor, kContrastFire, kContrastFactor,
  kSatFire, kSatFactor, kRemoveFire, kRemoveFraction
};

float draw_in(const Rng& r, uint64_t slot, const std::array<double, 2>& range) {
  return float(r.uniform(slot, range[0], range[1]));
}

Tensor flip_map(const Tensor& t, bool is_image) {  // W axis of [H][W][3] images or [..][H][W] maps
  Tensor out = Tensor::empty(t.shape());
  const float* s = t.data<float>();
  float* d = out.data<float>();
  if (is_image) {
    const int64_t H = t.dim(0), W = t.dim(1);
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x)
        for (int c = 0; c < 3; ++c) d[(y * W + x) * 3 + c] = s[(y * W + (W - 1 - x)) * 3 + c];
  } else {
    const int64_t W = t.dim(-1), rows = t.numel() / W;
    for (int64_t r = 0; r < rows; ++r)
      for (int64_t x = 0; x < W; ++x) d[r * W + x] = s[r * W + (W - 1 - x)];
  }
  return out;
}

Tensor crop_image(const Tensor& t, int64_t y0, int64_t x0, int64_t H, int64_t W) {  // [Hi][Wi][3]
  const int64_t Wi = t.dim(1);
  Tensor out = Tensor::empty({H, W, 3});
  const float* s = t.data<float>();
  float* d = out.data<float>();
  for (int64_t y = 0; y < H; ++y) std::copy_n(s + ((y + y0) * Wi + x0) * 3, W * 3, d + y * W * 3);
  return out;
}

Tensor crop_maps(const Tensor& t, int64_t y0, int64_t x0, int64_t H, int64_t W) {  // [..][Hi][Wi]
  const int64_t Hi = t.dim(-2), Wi = t.dim(-1), planes = t.numel() / (Hi * Wi);
  Shape shape = t.shape();
  shape[shape.size() - 2] = H, shape[shape.size() - 1] = W;
  Tensor out = Tensor::empty(shape);
  const float* s = t.data<float>();
  float* d = out.data<float>();
  for (int64_t p = 0; p < planes; ++p)
    for (int64_t y = 0; y < H; ++y) std::copy_n(s + (p * Hi + y + y0) * Wi + x0, W, d + (p * H + y) * W);
  return out;
}

float grey_of(float r, float g, float b) {  // uint8 truncation of the float32 luma
  float l = 0.2989f * r + 0.587f * g;
  l = l + 0.114f * b;
  return std::trunc(l < 0.0f ? 0.0f : l > 255.0f ? 255.0f : l);
}

float blend_u8(float f, float x, float cf, float other) {
  float v = f * x;
  v = v + cf * other;
  return std::trunc(v < 0.0f ? 0.0f : v > 255.0f ? 255.0f : v);
}

void check_image(const Tensor& image, const char* what) {
  if (image.dtype() != DType::F32 || image.rank() != 3 || image.dim(2) != 3)
    throw std::invalid_argument(std::string(what) + ": expected a float32 [H][W][3] image, got " +
                                shape_str(image.shape()));
}

std::vector<Tensor*> images_of(Sample& s) {
  std::vector<Tensor*> v;
  for (Tensor* t : {&s.image, &s.image_prev, &s.image_next, &s.image_stereo})
    if (t->defined()) v.push_back(t);
  return v;
}

}  // namespace

AugmentConfig AugmentConfig::void_reference() {
  AugmentConfig c;
  c.crop_height = 448, c.crop_width = 576;
  c.remove_range = {0.60, 0.95};
  return c;
}

AugmentConfig AugmentConfig::kitti_reference() {
  AugmentConfig c;
  c.crop_height = 320, c.crop_width = 768;
  c.remove_range = {0.20, 0.70};
  c.random_swap = true;
  return c;
}

AugmentConfig AugmentConfig::none() {
  AugmentConfig c;
  c.brightness = c.contrast = c.saturation = false;
  c.remove_points = false;
  return c;
}

Rng Augmenter::rng(int epoch, int64_t index, const char* purpose) const {
  return Rng(seed_, stream_id(purpose, (uint64_t(uint32_t(epoch)) << 40) ^ uint64_t(index)));
}

bool Augmenter::swap(int epoch, int64_t index) const {
  return cfg_.random_swap && rng(epoch, index, "augment").uniform(kSwap) < cfg_.swap_prob;
}

AugmentDraws Augmenter::draws(int epoch, int64_t index, int64_t H_img, int64_t W_img, double p_aug) const {
  const Rng r = rng(epoch, index, "augment");
  AugmentDraws d;
  d.swap = swap(epoch, index);
  if (cfg_.crop_height > 0 && cfg_.crop_width > 0) {
    if (cfg_.crop_height > H_img || cfg_.crop_width > W_img)
      throw std::invalid_argument("augment: crop " + std::to_string(cfg_.crop_height) + "x" +
                                  std::to_string(cfg_.crop_width) + " is larger than the image " +
                                  std::to_string(H_img) + "x" + std::to_string(W_img));
    d.x0 = int64_t(r.below(kCropX, uint64_t(W_img - cfg_.crop_width + 1)));
    d.vertical_random = r.uniform(kCropVertical) < cfg_.vertical_random_crop_prob;
    d.y0 = d.vertical_random ? int64_t(r.below(kCropY, uint64_t(H_img - cfg_.crop_height + 1)))
                             : (H_img - cfg_.crop_height) / 2;
  }
  d.gate = r.uniform(kGate) <= p_aug;
  const double q = cfg_.photometric_op_prob;
  d.brightness = cfg_.brightness && d.gate && r.uniform(kBrightFire) <= q;
  d.contrast = cfg_.contrast && d.gate && r.uniform(kContrastFire) <= q;
  d.saturation = cfg_.saturation && d.gate && r.uniform(kSatFire) <= q;
  d.brightness_factor = draw_in(r, kBrightFactor, cfg_.brightness_range);
  d.contrast_factor = draw_in(r, kContrastFactor, cfg_.contrast_range);
  d.saturation_factor = draw_in(r, kSatFactor, cfg_.saturation_range);
  d.remove = cfg_.remove_points && d.gate && r.uniform(kRemoveFire) <= cfg_.remove_prob;
  d.remove_fraction = draw_in(r, kRemoveFraction, cfg_.remove_range);
  return d;
}

AugmentDraws Augmenter::apply(Sample& s, int epoch, int64_t index, double p_aug) const {
  const AugmentDraws d = draws(epoch, index, s.height(), s.width(), p_aug);
  if (s.stream != (d.swap ? 1 : 0))
    throw std::logic_error("augment: sample " + std::to_string(index) + " was loaded with stream " +
                           std::to_string(s.stream) + " but the swap draw asks for stream " +
                           std::to_string(d.swap ? 1 : 0));
  if (d.swap) flip_horizontal(s, cfg_.mirror_cx);
  if (cfg_.crop_height > 0 && cfg_.crop_width > 0) crop_sample(s, d.y0, d.x0, cfg_.crop_height, cfg_.crop_width);
  for (Tensor* img : images_of(s)) {
    if (d.brightness) adjust_brightness(*img, d.brightness_factor);
    if (d.contrast) adjust_contrast(*img, d.contrast_factor);
    if (d.saturation) adjust_saturation(*img, d.saturation_factor);
  }
  if (d.remove) {
    remove_random_points(s.sparse_depth, d.remove_fraction, rng(epoch, index, "augment.remove.sparse"));
    if (cfg_.remove_from_ground_truth && s.ground_truth.defined())
      remove_random_points(s.ground_truth, d.remove_fraction, rng(epoch, index, "augment.remove.gt"));
    if (!cfg_.stale_validity) s.validity = validity_from_depth(s.sparse_depth);
  }
  return d;
}

void flip_horizontal(Sample& s, bool mirror_cx) {
  const int64_t W = s.width();
  for (Tensor* t : {&s.image, &s.image_prev, &s.image_next, &s.image_stereo})
    if (t->defined()) *t = flip_map(*t, true);
  for (Tensor* t : {&s.sparse_depth, &s.validity, &s.ground_truth, &s.teachers})
    if (t->defined()) *t = flip_map(*t, false);
  if (mirror_cx) s.K[2] = double(W - 1) - s.K[2];
  if (s.has_pose) {  // mirrored world: T' = S T S with S = diag(-1, 1, 1, 1)
    for (Mat4* T : {&s.T_to_prev, &s.T_to_next})
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
          if ((i == 0) != (j == 0)) (*T)[4 * i + j] = -(*T)[4 * i + j];
  }
  s.flipped = !s.flipped;
}

void crop_sample(Sample& s, int64_t y0, int64_t x0, int64_t H, int64_t W) {
  if (y0 < 0 || x0 < 0 || H <= 0 || W <= 0 || y0 + H > s.height() || x0 + W > s.width())
    throw std::invalid_argument("crop: window y0=" + std::to_string(y0) + " x0=" + std::to_string(x0) + " " +
                                std::to_string(H) + "x" + std::to_string(W) + " does not fit the image " +
                                s.image_path + " (" + std::to_string(s.height()) + "x" + std::to_string(s.width()) +
                                ")");
  for (Tensor* t : {&s.image, &s.image_prev, &s.image_next, &s.image_stereo})
    if (t->defined()) *t = crop_image(*t, y0, x0, H, W);
  for (Tensor* t : {&s.sparse_depth, &s.validity, &s.ground_truth, &s.teachers})
    if (t->defined()) *t = crop_maps(*t, y0, x0, H, W);
  s.K[2] -= double(x0);
  s.K[5] -= double(y0);
}

void adjust_brightness(Tensor& image, float f) {
  check_image(image, "adjust_brightness");
  float* p = image.data<float>();
  for (int64_t i = 0; i < image.numel(); ++i) p[i] = blend_u8(f, p[i], float(1.0 - double(f)), 0.0f);
}

void adjust_contrast(Tensor& image, float f) {
  check_image(image, "adjust_contrast");
  float* p = image.data<float>();
  const int64_t n = image.numel() / 3;
  double sum = 0;
  for (int64_t i = 0; i < n; ++i) sum += grey_of(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  const float m = float(sum / double(n));
  const float cf = float(1.0 - double(f));
  for (int64_t i = 0; i < image.numel(); ++i) p[i] = blend_u8(f, p[i], cf, m);
}

void adjust_saturation(Tensor& image, float f) {
  check_image(image, "adjust_saturation");
  float* p = image.data<float>();
  const int64_t n = image.numel() / 3;
  const float cf = float(1.0 - double(f));
  for (int64_t i = 0; i < n; ++i) {
    const float g = grey_of(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    for (int c = 0; c < 3; ++c) p[3 * i + c] = blend_u8(f, p[3 * i + c], cf, g);
  }
}

int64_t remove_random_points(Tensor& map, float fraction, const Rng& rng) {
  float* p = map.data<float>();
  std::vector<int64_t> nz;
  for (int64_t i = 0; i < map.numel(); ++i)
    if (p[i] > 0) nz.push_back(i);
  const int64_t n = int64_t(nz.size());
  const int64_t k = int64_t(fraction * float(n));
  for (int64_t j = 0; j < k; ++j) {  // partial Fisher–Yates: nz[0..k) is a uniform random k-subset
    const int64_t r = j + int64_t(rng.below(uint64_t(j), uint64_t(n - j)));
    std::swap(nz[std::size_t(j)], nz[std::size_t(r)]);
    p[nz[std::size_t(j)]] = 0.0f;
  }
  return k;
}

}  // namespace mondi::data
