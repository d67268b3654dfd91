#pragma once
// Reading images and depth maps whatever their container: PNG (engine/png.h) or PGM/PPM
// (engine/pnm.h), told apart by the file's first bytes, not its extension. Every reader of the
// project that takes an RGB image, a depth map, a validity map or a teacher map goes through here.
// Errors name the file.
#include <string>

#include "engine/png.h"
#include "engine/tensor.h"

namespace mondi {

// 8-bit image converted to `channels` (1..4); fails for 16-bit files.
Image8 read_image8(const std::string& path, int channels = 3);
// 16-bit single-channel map; fails for anything else.
Image16 read_image16(const std::string& path);
// True for a 16-bit file (PNG bit depth 16, PGM/PPM maxval > 255).
bool image_is_16bit(const std::string& path);
// True for the extensions the readers above are meant for (.png, .pgm, .ppm, .pnm; any case).
bool has_image_extension(const std::string& path);

// Depth map as an [H][W] float tensor in metres: a 16-bit single-channel file, metres = value / scale.
Tensor read_depth_image(const std::string& path, double scale = 256.0);
// RGB image as an [H][W][3] float tensor with values in [0, 255] (integral), as the reference loads it.
Tensor read_rgb_image(const std::string& path);

}  // namespace mondi
