#pragma once
// PNG input/output (stb_image for decoding and for zlib; a 16-bit writer of our own since
// stb_image_write writes 8-bit only). Errors throw std::runtime_error naming the file.
//
// Conventions (docs/reference-behaviour.md §Files): RGB images are 8-bit RGB; depth-like maps are 16-bit
// single-channel with metres = value / 256 and 0 = missing; writing uses value = floor(depth·256),
// clamped to [0, 65535].
#include <cstdint>
#include <string>
#include <vector>

#include "engine/tensor.h"

namespace mondi {

struct Image8 {   // interleaved 8-bit, row-major
  int H = 0, W = 0, C = 0;
  std::vector<uint8_t> px;
};
struct Image16 {  // single channel 16-bit
  int H = 0, W = 0;
  std::vector<uint16_t> px;
};

Image8 read_png8(const std::string& path, int channels = 3);  // converts grey/RGBA to `channels`
Image16 read_png16(const std::string& path);                  // fails unless the file is 16-bit, 1 channel
bool png_is_16bit(const std::string& path);
// The same, from the file's bytes already in memory (`path` only names it in errors).
Image8 decode_png8(const std::string& path, const std::string& bytes, int channels = 3);
Image16 decode_png16(const std::string& path, const std::string& bytes);
bool png_is_16bit(const std::string& path, const std::string& bytes);
void write_png8(const std::string& path, const Image8& img);
void write_png16(const std::string& path, const Image16& img);

// Depth map [H][W] in metres as value = floor(depth·scale). (Reading, from PNG or PGM: engine/image_file.h.)
void write_depth_png(const std::string& path, const Tensor& depth_hw, double scale = 256.0);

}  // namespace mondi
