#include "model/teachers/ip_basic.h"

#include <stdexcept>
#include <string>
#include <vector>

#include "model/teachers/image_filters.h"
#include "model/teachers/nearest_fill.h"
#include "model/teachers/teacher.h"

namespace mondi::teachers {

namespace {

constexpr float kEmpty = 0.1f;  // the paper's threshold for "no depth" on the inverted map

void fill_empty_from(Plane& a, const Plane& src) {
  for (std::size_t i = 0; i < a.v.size(); ++i)
    if (a.v[i] < kEmpty) a.v[i] = src.v[i];
}
void copy_at_valid(Plane& a, const Plane& src) {
  for (std::size_t i = 0; i < a.v.size(); ++i)
    if (a.v[i] > kEmpty) a.v[i] = src.v[i];
}

void check_options(const IpBasicOptions& o) {
  auto odd = [](int s, const char* name) {
    if (s < 1 || s % 2 == 0)
      throw std::invalid_argument(std::string("ip_basic: ") + name + " must be odd and positive, got " +
                                  std::to_string(s));
  };
  if (!(o.max_depth > 0.2)) throw std::invalid_argument("ip_basic: max_depth must be > 0.2 m");
  if (o.diamond_radius < 0) throw std::invalid_argument("ip_basic: diamond_radius must be >= 0");
  odd(o.closing_size, "closing_size");
  odd(o.small_fill_size, "small_fill_size");
  odd(o.large_fill_size, "large_fill_size");
  if (o.large_fill_repeats < 0) throw std::invalid_argument("ip_basic: large_fill_repeats must be >= 0");
  if (o.median_size != 0) odd(o.median_size, "median_size");
  if (o.blur != IpBasicOptions::Blur::None) odd(o.blur_size, "blur_size");
}

}  // namespace

IpBasicOptions ip_basic_lidar_options() { return IpBasicOptions{}; }

// VIO density: ~1500 points on 640×480 are ~14 px apart on average (LiDAR scan rows ~4 px), and
// clustered at corners with large textureless gaps, so the 7×7 small-hole fill of the paper leaves
// most of the frame to the 31×31 large-hole fill. The VIO kernels: a radius-3 diamond (7×7) for the
// first dilation, the paper's 5×5 closure, an 11×11 small-hole fill, the 31×31 large-hole fill applied
// up to 3 times (reach 45 px), 7×7 median and 7×7 Gaussian (σ = 1.5), and no extension to the top
// (VIO points cover the whole frame; a column's top-most point copied upward over a textureless
// ceiling or wall is worse than the 2-D fill). Chosen by a small grid search on one frame
// (sun3d-studyroom frame 0, 1500 simulated corners; MAE 203 mm vs 213 mm with the paper's kernels);
// larger first dilations (radius 4–6) fatten foreground objects and were worse (212–263 mm).
IpBasicOptions ip_basic_vio_options() {
  IpBasicOptions o;
  o.diamond_radius = 3;
  o.closing_size = 5;
  o.small_fill_size = 11;
  o.extend_to_top = false;
  o.large_fill_size = 31;
  o.large_fill_repeats = 3;
  o.median_size = 7;
  o.blur_size = 7;
  o.gaussian_sigma = 1.5;
  return o;
}

Tensor ip_basic(const Tensor& sparse, const IpBasicOptions& opt) {
  check_teacher_inputs(sparse, Tensor(), Tensor(), "ip_basic", false);
  check_options(opt);
  const int H = int(sparse.dim(0)), W = int(sparse.dim(1));
  const float* z = sparse.data<float>();
  const float dmax = float(opt.max_depth);
  Plane a(H, W);
  for (std::size_t i = 0; i < a.v.size(); ++i) a.v[i] = z[i] > kEmpty ? dmax - z[i] : 0.f;
  for (float& v : a.v)
    if (v < kEmpty) v = 0.f;  // points at or beyond max_depth − 0.1 count as missing

  a = dilate_diamond(a, opt.diamond_radius);
  a = erode_square(dilate_square(a, opt.closing_size), opt.closing_size);
  fill_empty_from(a, dilate_square(a, opt.small_fill_size));
  if (opt.extend_to_top) {
    for (int x = 0; x < W; ++x) {
      int top = 0;
      while (top < H && a.at(top, x) <= kEmpty) ++top;
      if (top == H) continue;
      for (int y = 0; y < top; ++y) a.at(y, x) = a.at(top, x);
    }
  }
  for (int rep = 0; rep < opt.large_fill_repeats; ++rep) fill_empty_from(a, dilate_square(a, opt.large_fill_size));
  if (opt.fill_remaining) {
    std::vector<uint8_t> valid(a.v.size());
    bool all = true;
    for (std::size_t i = 0; i < a.v.size(); ++i) {
      valid[i] = a.v[i] > kEmpty;
      all = all && valid[i];
    }
    if (!all) {
      NearestLabels nl = nearest_labels(valid, H, W);
      for (std::size_t i = 0; i < valid.size(); ++i)
        if (!valid[i]) a.v[i] = a.v[nl.label[i]];
    }
  }
  if (opt.median_size > 1) copy_at_valid(a, median_filter(a, opt.median_size));
  if (opt.blur == IpBasicOptions::Blur::Gaussian)
    copy_at_valid(a, gaussian_blur(a, opt.blur_size, opt.gaussian_sigma));
  else if (opt.blur == IpBasicOptions::Blur::Bilateral)
    copy_at_valid(a, bilateral_filter(a, opt.blur_size, opt.bilateral_sigma_space, opt.bilateral_sigma_range));

  Tensor out = Tensor::zeros({H, W});
  float* o = out.data<float>();
  for (std::size_t i = 0; i < a.v.size(); ++i)
    if (a.v[i] > kEmpty) o[i] = dmax - a.v[i];
  return out;
}

Tensor ip_basic_lidar(const Tensor& sparse, const Tensor& image, const Tensor& K) {
  check_teacher_inputs(sparse, image, K, "ip_basic", false);
  return ip_basic(sparse, ip_basic_lidar_options());
}

Tensor ip_basic_vio(const Tensor& sparse, const Tensor& image, const Tensor& K) {
  check_teacher_inputs(sparse, image, K, "ip_basic_vio", false);
  return ip_basic(sparse, ip_basic_vio_options());
}

}  // namespace mondi::teachers
