#pragma once
// Single-channel image filters used by the classical teachers (morphology, median, Gaussian,
// bilateral), on row-major float planes. All are exact, deterministic reference loops.
#include <vector>

namespace mondi::teachers {

struct Plane {
  int H = 0, W = 0;
  std::vector<float> v;
  Plane() = default;
  Plane(int h, int w, float fill = 0.f) : H(h), W(w), v(std::size_t(h) * w, fill) {}
  float& at(int y, int x) { return v[std::size_t(y) * W + x]; }
  float at(int y, int x) const { return v[std::size_t(y) * W + x]; }
};

// out(p) = max over the kernel window around p of a; pixels outside the image are ignored.
Plane dilate_diamond(const Plane& a, int radius);  // window |dx| + |dy| <= radius
Plane dilate_square(const Plane& a, int size);     // size×size window, size odd
Plane erode_square(const Plane& a, int size);      // min instead of max
// Median of the size×size window (size odd), border replicated (clamped coordinates).
Plane median_filter(const Plane& a, int size);
// Normalised Gaussian of the size×size window, separable, border reflected without repeating the
// edge pixel (x[-1] = x[1]); sigma <= 0 selects 0.3·((size − 1)/2 − 1) + 0.8.
Plane gaussian_blur(const Plane& a, int size, double sigma);
// out(p) = Σ_q w_s(q − p) w_r(a(q) − a(p)) a(q) / Σ_q w_s w_r over the disk |q − p| <= size/2,
// w_s(d) = exp(−|d|²/(2σ_s²)), w_r(t) = exp(−t²/(2σ_r²)); border reflected as in gaussian_blur.
Plane bilateral_filter(const Plane& a, int size, double sigma_space, double sigma_range);

}  // namespace mondi::teachers
