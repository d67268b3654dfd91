#include "engine/pnm.h"

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "engine/file_reader.h"

namespace mondi {
namespace {

constexpr int64_t kMaxSide = 16384;
constexpr int64_t kMaxPixels = int64_t(1) << 26;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// Cursor over the header and ASCII raster: whitespace and '#' comments (to the end of the line)
// separate decimal tokens.
class Tokens {
 public:
  Tokens(const std::string& path, const std::string& b, std::size_t pos) : path_(path), b_(b), pos_(pos) {}
  std::size_t pos() const { return pos_; }
  void skip_separators() {
    while (pos_ < b_.size()) {
      if (is_space(b_[pos_])) {
        ++pos_;
      } else if (b_[pos_] == '#') {
        while (pos_ < b_.size() && b_[pos_] != '\n' && b_[pos_] != '\r') ++pos_;
      } else {
        break;
      }
    }
  }
  // A non-negative decimal number ≤ max; `what` names it in errors.
  int64_t number(const std::string& what, int64_t max) {
    skip_separators();
    if (pos_ >= b_.size()) fail("truncated: no " + what);
    if (b_[pos_] < '0' || b_[pos_] > '9') fail("expected a number for " + what + " at byte " + std::to_string(pos_));
    int64_t v = 0;
    while (pos_ < b_.size() && b_[pos_] >= '0' && b_[pos_] <= '9') {
      v = v * 10 + (b_[pos_] - '0');
      if (v > max) fail(what + " exceeds " + std::to_string(max));
      ++pos_;
    }
    if (pos_ < b_.size() && !is_space(b_[pos_]) && b_[pos_] != '#')
      fail("unexpected character after " + what + " at byte " + std::to_string(pos_));
    return v;
  }
  // The single whitespace byte that ends a binary header.
  void header_end() {
    if (pos_ >= b_.size() || !is_space(b_[pos_])) fail("truncated: no whitespace after maxval");
    ++pos_;
  }
  bool only_space_left() {
    skip_separators();
    return pos_ == b_.size();
  }
  [[noreturn]] void fail(const std::string& what) const { throw FormatError(path_, "pnm: " + what); }

 private:
  const std::string& path_;
  const std::string& b_;
  std::size_t pos_;
};

struct Header {
  PnmInfo info;
  bool binary = false;
  std::size_t raster = 0;  // byte offset of the raster (binary) or of the first sample (ASCII)
};

Header parse_header(const std::string& path, const std::string& b) {
  Tokens t(path, b, 0);
  if (!looks_like_pnm(b)) t.fail("not a PGM/PPM file (no 'P2', 'P3', 'P5' or 'P6' signature)");
  const char kind = b[1];
  if (kind == '1' || kind == '4') t.fail("PBM bitmaps (P" + std::string(1, kind) + ") are not supported; use PGM or PPM");
  if (kind == '7') t.fail("PAM files (P7) are not supported; use PGM or PPM");
  Tokens h_t(path, b, 2);
  Header h;
  h.binary = kind == '5' || kind == '6';
  h.info.C = kind == '3' || kind == '6' ? 3 : 1;
  h.info.W = int(h_t.number("width", kMaxSide));
  h.info.H = int(h_t.number("height", kMaxSide));
  h.info.maxval = int(h_t.number("maxval", 65535));
  if (h.info.W < 1 || h.info.H < 1 || int64_t(h.info.W) * h.info.H > kMaxPixels)
    t.fail("image size " + std::to_string(h.info.W) + "x" + std::to_string(h.info.H) + " outside 1.." +
           std::to_string(kMaxSide) + " per side and " + std::to_string(kMaxPixels) + " pixels");
  if (h.info.maxval < 1) t.fail("maxval 0 (must be 1..65535)");
  if (h.binary) {
    h_t.header_end();
    h.raster = h_t.pos();
    const uint64_t need = uint64_t(h.info.W) * uint64_t(h.info.H) * uint64_t(h.info.C) * (h.info.is16() ? 2u : 1u);
    const uint64_t have = b.size() - h.raster;
    if (have < need)
      t.fail("truncated: the raster needs " + std::to_string(need) + " bytes, the file holds " + std::to_string(have));
    Tokens tail(path, b, std::size_t(h.raster + need));
    if (!tail.only_space_left())
      t.fail(std::to_string(have - need) + " bytes after the raster (files holding several images are not supported)");
  } else {
    h.raster = h_t.pos();
  }
  return h;
}

// Every sample of the file in raster order (W·H·C values, each ≤ maxval).
std::vector<uint16_t> read_samples(const std::string& path, const std::string& b, const Header& h) {
  const std::size_t n = std::size_t(h.info.W) * std::size_t(h.info.H) * std::size_t(h.info.C);
  std::vector<uint16_t> v(n);
  Tokens t(path, b, h.raster);
  const auto* u = reinterpret_cast<const unsigned char*>(b.data()) + h.raster;
  for (std::size_t i = 0; i < n; ++i) {
    uint32_t s;
    if (!h.binary) s = uint32_t(t.number("sample " + std::to_string(i), 65535));
    else if (h.info.is16()) s = uint32_t(u[2 * i]) << 8 | u[2 * i + 1];
    else s = u[i];
    if (s > uint32_t(h.info.maxval))
      t.fail("sample " + std::to_string(i) + " is " + std::to_string(s) + ", above maxval " + std::to_string(h.info.maxval));
    v[i] = uint16_t(s);
  }
  if (!h.binary && !t.only_space_left()) t.fail("data after the last sample (files holding several images are not supported)");
  return v;
}

std::string describe(const PnmInfo& i) {
  return std::string(i.is16() ? "a 16-bit " : "an 8-bit ") + (i.C == 1 ? "PGM" : "PPM") + " (maxval " +
         std::to_string(i.maxval) + ")";
}

}  // namespace

bool looks_like_pnm(const std::string& b) { return b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '7'; }

PnmInfo probe_pnm(const std::string& path, const std::string& bytes) { return parse_header(path, bytes).info; }

Image8 decode_pnm8(const std::string& path, const std::string& bytes, int channels) {
  if (channels < 1 || channels > 4) throw std::invalid_argument("decode_pnm8: channels must be 1..4 (" + path + ")");
  const Header h = parse_header(path, bytes);
  if (h.info.is16()) throw FormatError(path, "pnm: expected an 8-bit image, got " + describe(h.info));
  const std::vector<uint16_t> s = read_samples(path, bytes, h);
  const std::size_t n = std::size_t(h.info.W) * std::size_t(h.info.H);
  auto level = [&](uint16_t v) -> uint8_t {
    return h.info.maxval == 255 ? uint8_t(v) : uint8_t((uint32_t(v) * 255u * 2u + uint32_t(h.info.maxval)) / (2u * uint32_t(h.info.maxval)));
  };
  Image8 img;
  img.H = h.info.H, img.W = h.info.W, img.C = channels;
  img.px.resize(n * std::size_t(channels));
  for (std::size_t p = 0; p < n; ++p) {
    uint8_t r, g, bl;
    if (h.info.C == 1) {
      r = g = bl = level(s[p]);
    } else {
      r = level(s[3 * p]), g = level(s[3 * p + 1]), bl = level(s[3 * p + 2]);
    }
    uint8_t* o = img.px.data() + p * std::size_t(channels);
    const uint8_t y = h.info.C == 1 ? r : uint8_t((uint32_t(r) * 77 + uint32_t(g) * 150 + uint32_t(bl) * 29) >> 8);
    switch (channels) {
      case 1: o[0] = y; break;
      case 2: o[0] = y, o[1] = 255; break;
      case 3: o[0] = r, o[1] = g, o[2] = bl; break;
      default: o[0] = r, o[1] = g, o[2] = bl, o[3] = 255; break;
    }
  }
  return img;
}

Image16 decode_pnm16(const std::string& path, const std::string& bytes) {
  const Header h = parse_header(path, bytes);
  if (!h.info.is16() || h.info.C != 1)
    throw FormatError(path, "pnm: expected a 16-bit single-channel PGM, got " + describe(h.info));
  Image16 img;
  img.H = h.info.H, img.W = h.info.W;
  img.px = read_samples(path, bytes, h);
  return img;
}

}  // namespace mondi
