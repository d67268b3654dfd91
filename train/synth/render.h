#pragma once
// Pinhole ray casting of a Scene. Pixel (u, v) (integer coordinates are pixel centres) looks along
// d = R_cw K⁻¹ [u, v, 1]ᵀ; the hit parameter along this unnormalised d is the z-depth. The colour is
// the radiance of the pixel-centre ray, averaged with four rotated-grid sub-pixel rays where the image
// has edges or fine texture (anti-aliasing),
// tone-mapped as round(255 · clamp(exposure · L, 0, 1)^(1/γ)); the depth is that of the centre ray.
#include <cstdint>
#include <vector>

#include "train/synth/geometry.h"
#include "train/synth/scene.h"

namespace mondi::synth {

struct Intrinsics {
  double fx = 1, fy = 1, cx = 0, cy = 0;
};

struct View {
  int height = 0, width = 0;
  Intrinsics K;
  Rigid camera_to_world;
};

struct RenderOptions {
  bool antialias = true;
  double exposure = 1.0;
  double gamma = 2.2;
  double max_depth = 0;  // > 0: depths beyond it are stored as 0 (missing)
};

struct Frame {
  int height = 0, width = 0;
  std::vector<uint8_t> rgb;  // [H][W][3]
  std::vector<float> depth;  // [H][W], metres (z-depth), 0 = nothing hit
};

// Rows are rendered in parallel (OpenMP); every pixel is a pure function of its coordinates.
Frame render(const Scene& scene, const View& view, const RenderOptions& options = {});

// The camera ray of pixel coordinates (u, v) in world coordinates (origin, unnormalised direction).
void camera_ray(const View& view, double u, double v, Vec3* origin, Vec3* direction);

}  // namespace mondi::synth
