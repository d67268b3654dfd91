#pragma once
// A fixed-width 5×7 bitmap font for printable ASCII (32..126), drawn for this project. Each glyph is
// 7 rows of 5 bits (bit 4 = leftmost column); a character cell is 6×8 (one column and one row of
// spacing). Characters outside 32..126 draw as '?'.
#include <array>
#include <cstdint>
#include <string_view>

namespace mondi::font {

constexpr int kGlyphW = 5, kGlyphH = 7;  // inked part of a glyph
constexpr int kCellW = 6, kCellH = 8;    // advance per character and line height

using Glyph = std::array<uint8_t, kGlyphH>;

// The rows of `c` (top row first).
const Glyph& glyph(char c);
// Whether column x (0 = left), row y (0 = top) of `c`'s glyph is inked.
bool ink(char c, int x, int y);
// Width in pixels of `text` at integer `scale`: n characters take n·6·scale minus the trailing
// spacing column (0 for an empty text).
int text_width(std::string_view text, int scale = 1);
// Height in pixels of one line at `scale` (the inked 7 rows).
inline int text_height(int scale = 1) { return kGlyphH * scale; }

}  // namespace mondi::font
