#pragma once
// Netpbm grey and colour maps (PGM, PPM), the format several public RGB-D datasets ship depth in.
// Accepted: P5 / P6 (binary) and P2 / P3 (ASCII) with maxval 1..65535; samples are one byte when
// maxval ≤ 255 and two bytes, most significant first, otherwise. One image per file (bytes after the
// raster other than trailing whitespace are an error, so nothing is dropped silently); PBM (P1/P4)
// and PAM (P7) are refused by name. Sizes obey the same limits as PNG (engine/png.h).
//
// Sample values: 16-bit maps are returned as stored (depth codes; maxval only bounds them). 8-bit
// maps with maxval ≠ 255 are rescaled to 0..255 as round(v · 255 / maxval), since they are intensities.
#include <string>

#include "engine/png.h"

namespace mondi {

// True when `bytes` starts like a PGM/PPM/PBM/PAM file ('P' and a digit 1..7).
bool looks_like_pnm(const std::string& bytes);

struct PnmInfo {
  int W = 0, H = 0, C = 0;  // C = 1 (PGM) or 3 (PPM)
  int maxval = 0;
  bool is16() const { return maxval > 255; }
};

// Parses the header (and, for binary files, checks the raster length). Errors name `path`.
PnmInfo probe_pnm(const std::string& path, const std::string& bytes);
// 8-bit maps converted to `channels` (grey → replicated, RGB → grey as luma (77R + 150G + 29B) >> 8,
// alpha = 255), as read_png8 converts PNGs. Fails for 16-bit maps.
Image8 decode_pnm8(const std::string& path, const std::string& bytes, int channels);
// 16-bit single-channel maps only.
Image16 decode_pnm16(const std::string& path, const std::string& bytes);

}  // namespace mondi
