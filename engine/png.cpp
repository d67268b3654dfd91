#include "engine/png.h"

#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "engine/crc32.h"
#include "engine/file_reader.h"
#include "engine/file_writer.h"

#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_FAILURE_USERMSG
#include <stb/stb_image.h>
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

namespace mondi {
namespace {

std::runtime_error png_error(const std::string& path, const std::string& what) {
  return std::runtime_error("png: " + path + ": " + what);
}

constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

// Largest image the readers accept: 16384 on a side and 2^26 pixels (8× a 16-megapixel frame's
// pixel count would be far beyond any depth-completion input); files up to 512 MiB.
constexpr uint32_t kMaxSide = 16384;
constexpr uint64_t kMaxPixels = uint64_t(1) << 26;
constexpr uint64_t kMaxFileBytes = uint64_t(512) << 20;

std::string stb_reason() {
  const char* r = stbi_failure_reason();
  return r ? r : "unknown decoder error";
}

struct PngInfo {
  int W = 0, H = 0, C = 0;
  bool is16 = false;
};

// Walks every chunk before anything is decoded (PNG spec §5): each length must fit in the file and be
// at most 2^31 − 1, each CRC-32 must match, IHDR must come first with a valid size, bit depth and
// colour type, the critical chunks must be known, IDAT must exist and IEND must end the stream.
// stb_image checks none of the CRCs, so without this a damaged file would decode to garbage.
PngInfo validate(const std::string& path, const std::string& buf) {
  ByteReader r(buf, "png: " + path);
  if (buf.size() < 8 || std::memcmp(buf.data(), kSignature, 8) != 0) r.fail("not a PNG file (bad signature)");
  r.take(8, "signature");
  PngInfo info;
  bool have_ihdr = false, have_plte = false, have_idat = false, have_iend = false;
  int colour_type = -1;
  for (int index = 0; !have_iend; ++index) {
    if (r.remaining() == 0) r.fail("truncated: no IEND chunk");
    const std::size_t at = r.pos();
    const uint32_t len = r.be32("chunk length");
    if (len > 0x7FFFFFFFu) r.fail("chunk length " + std::to_string(len) + " at byte " + std::to_string(at) + " exceeds 2^31-1");
    const char* type = r.take(4, "chunk type");
    for (int k = 0; k < 4; ++k)
      if (!std::isalpha(static_cast<unsigned char>(type[k])))
        r.fail("bad chunk type at byte " + std::to_string(at + 4));
    const std::string name(type, 4);
    const auto* data = reinterpret_cast<const uint8_t*>(r.take(len, "chunk " + name + " (declared " + std::to_string(len) + " bytes)"));
    const uint32_t stored = r.be32("CRC of chunk " + name);
    if (crc32(data, len, crc32(type, 4)) != stored) r.fail("CRC mismatch in chunk " + name + " at byte " + std::to_string(at) + " (file damaged)");
    if (index == 0 && name != "IHDR") r.fail("first chunk is " + name + ", not IHDR");
    if (name == "IHDR") {
      if (have_ihdr) r.fail("second IHDR chunk");
      if (len != 13) r.fail("IHDR has " + std::to_string(len) + " bytes, not 13");
      have_ihdr = true;
      auto be = [&](int o) { return uint32_t(data[o]) << 24 | uint32_t(data[o + 1]) << 16 | uint32_t(data[o + 2]) << 8 | data[o + 3]; };
      const uint32_t w = be(0), h = be(4);
      const int depth = data[8];
      colour_type = data[9];
      if (w == 0 || h == 0 || w > kMaxSide || h > kMaxSide || uint64_t(w) * h > kMaxPixels)
        r.fail("image size " + std::to_string(w) + "x" + std::to_string(h) + " outside 1.." + std::to_string(kMaxSide) +
               " per side and " + std::to_string(kMaxPixels) + " pixels");
      const bool ok_depth = colour_type == 0   ? (depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16)
                            : colour_type == 3 ? (depth == 1 || depth == 2 || depth == 4 || depth == 8)
                            : (colour_type == 2 || colour_type == 4 || colour_type == 6) && (depth == 8 || depth == 16);
      if (!ok_depth) r.fail("invalid bit depth " + std::to_string(depth) + " for colour type " + std::to_string(colour_type));
      if (data[10] != 0 || data[11] != 0 || data[12] > 1) r.fail("invalid compression, filter or interlace method in IHDR");
      info.W = int(w), info.H = int(h);
      info.C = colour_type == 0 ? 1 : colour_type == 2 ? 3 : colour_type == 3 ? 3 : colour_type == 4 ? 2 : 4;
      info.is16 = depth == 16;
    } else if (name == "PLTE") {
      if (have_idat) r.fail("PLTE after IDAT");
      if (len == 0 || len % 3 != 0 || len > 768) r.fail("invalid PLTE length " + std::to_string(len));
      have_plte = true;
    } else if (name == "IDAT") {
      have_idat = true;
    } else if (name == "IEND") {
      if (len != 0) r.fail("IEND chunk with data");
      have_iend = true;
    } else if (std::isupper(static_cast<unsigned char>(name[0]))) {
      r.fail("unknown critical chunk " + name);
    }
  }
  if (!have_idat) r.fail("no image data (IDAT chunk)");
  if (colour_type == 3 && !have_plte) r.fail("palette image without PLTE chunk");
  return info;
}

std::string read_file(const std::string& path) { return read_file_bytes(path, kMaxFileBytes, "png"); }

PngInfo probe(const std::string& path, const std::string& buf) {
  PngInfo info = validate(path, buf);
  int w = 0, h = 0, c = 0;
  if (!stbi_info_from_memory(reinterpret_cast<const stbi_uc*>(buf.data()), int(buf.size()), &w, &h, &c) ||
      w != info.W || h != info.H)
    throw png_error(path, "corrupt PNG header (" + stb_reason() + ")");
  return info;
}

std::string describe(const PngInfo& i) {
  return std::to_string(i.is16 ? 16 : 8) + "-bit with " + std::to_string(i.C) + " channel" + (i.C == 1 ? "" : "s");
}

void write_atomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

void put_be32(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(uint8_t(v >> s));
}

void put_chunk(std::vector<uint8_t>& out, const char type[4], const uint8_t* data, std::size_t n) {
  put_be32(out, uint32_t(n));
  std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  put_be32(out, crc32(out.data() + start, n + 4));
}

// PNG filter selection per row among None (0), Sub (1) and Up (2) by the minimum sum of |residual|
// taken as signed bytes (the usual heuristic); bpp = 2 bytes per 16-bit grey sample.
void filter_rows(const std::vector<uint8_t>& raw, int H, std::size_t stride, std::vector<uint8_t>& out) {
  constexpr std::size_t bpp = 2;
  out.assign(std::size_t(H) * (stride + 1), 0);
  std::vector<uint8_t> cand[3];
  for (auto& c : cand) c.resize(stride);
  for (int y = 0; y < H; ++y) {
    const uint8_t* row = raw.data() + std::size_t(y) * stride;
    const uint8_t* up = y > 0 ? row - stride : nullptr;
    uint64_t best_cost = UINT64_MAX;
    int best = 0;
    for (int f = 0; f < 3; ++f) {
      uint64_t cost = 0;
      for (std::size_t i = 0; i < stride; ++i) {
        uint8_t pred = 0;
        if (f == 1) pred = i >= bpp ? row[i - bpp] : 0;
        else if (f == 2) pred = up ? up[i] : 0;
        uint8_t r = uint8_t(row[i] - pred);
        cand[f][i] = r;
        cost += uint64_t(std::abs(int(int8_t(r))));
      }
      if (cost < best_cost) best_cost = cost, best = f;
    }
    uint8_t* dst = out.data() + std::size_t(y) * (stride + 1);
    dst[0] = uint8_t(best);
    std::memcpy(dst + 1, cand[best].data(), stride);
  }
}

void append_to_vector(void* ctx, void* data, int size) {
  auto* v = static_cast<std::vector<uint8_t>*>(ctx);
  auto* p = static_cast<uint8_t*>(data);
  v->insert(v->end(), p, p + size);
}

}  // namespace

bool png_is_16bit(const std::string& path) { return png_is_16bit(path, read_file(path)); }
bool png_is_16bit(const std::string& path, const std::string& buf) { return probe(path, buf).is16; }

Image8 read_png8(const std::string& path, int channels) { return decode_png8(path, read_file(path), channels); }
Image16 read_png16(const std::string& path) { return decode_png16(path, read_file(path)); }

Image8 decode_png8(const std::string& path, const std::string& buf, int channels) {
  if (channels < 1 || channels > 4) throw std::invalid_argument("read_png8: channels must be 1..4 (" + path + ")");
  PngInfo info = probe(path, buf);
  if (info.is16) throw png_error(path, "expected an 8-bit PNG, got " + describe(info));
  int w = 0, h = 0, c = 0;
  stbi_uc* px = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(buf.data()), int(buf.size()), &w, &h, &c, channels);
  if (!px) throw png_error(path, "corrupt PNG (" + stb_reason() + ")");
  if (w != info.W || h != info.H) {
    stbi_image_free(px);
    throw png_error(path, "decoded size differs from the header");
  }
  Image8 img;
  img.H = h, img.W = w, img.C = channels;
  img.px.assign(px, px + std::size_t(w) * h * channels);
  stbi_image_free(px);
  return img;
}

Image16 decode_png16(const std::string& path, const std::string& buf) {
  PngInfo info = probe(path, buf);
  if (!info.is16 || info.C != 1)
    throw png_error(path, "expected a 16-bit single-channel PNG, got " + describe(info));
  int w = 0, h = 0, c = 0;
  stbi_us* px = stbi_load_16_from_memory(reinterpret_cast<const stbi_uc*>(buf.data()), int(buf.size()), &w, &h, &c, 1);
  if (!px) throw png_error(path, "corrupt PNG (" + stb_reason() + ")");
  if (w != info.W || h != info.H) {
    stbi_image_free(px);
    throw png_error(path, "decoded size differs from the header");
  }
  Image16 img;
  img.H = h, img.W = w;
  img.px.assign(px, px + std::size_t(w) * h);
  stbi_image_free(px);
  return img;
}

void write_png8(const std::string& path, const Image8& img) {
  if (img.H <= 0 || img.W <= 0 || img.C < 1 || img.C > 4 || img.px.size() != std::size_t(img.H) * img.W * img.C)
    throw std::invalid_argument("write_png8: " + path + ": bad image (H=" + std::to_string(img.H) + " W=" +
                                std::to_string(img.W) + " C=" + std::to_string(img.C) + " px=" +
                                std::to_string(img.px.size()) + ")");
  std::vector<uint8_t> bytes;
  if (!stbi_write_png_to_func(append_to_vector, &bytes, img.W, img.H, img.C, img.px.data(), img.W * img.C))
    throw png_error(path, "encoding failed");
  write_atomic(path, bytes);
}

void write_png16(const std::string& path, const Image16& img) {
  if (img.H <= 0 || img.W <= 0 || img.px.size() != std::size_t(img.H) * img.W)
    throw std::invalid_argument("write_png16: " + path + ": bad image (H=" + std::to_string(img.H) + " W=" +
                                std::to_string(img.W) + " px=" + std::to_string(img.px.size()) + ")");
  const std::size_t stride = std::size_t(img.W) * 2;
  std::vector<uint8_t> raw(stride * img.H);
  for (std::size_t i = 0; i < img.px.size(); ++i) {
    raw[2 * i] = uint8_t(img.px[i] >> 8);
    raw[2 * i + 1] = uint8_t(img.px[i] & 0xFF);
  }
  std::vector<uint8_t> filtered;
  filter_rows(raw, img.H, stride, filtered);
  int zlen = 0;
  unsigned char* z = stbi_zlib_compress(filtered.data(), int(filtered.size()), &zlen, 8);
  if (!z) throw png_error(path, "zlib compression failed");

  std::vector<uint8_t> out(kSignature, kSignature + 8);
  std::vector<uint8_t> ihdr;
  put_be32(ihdr, uint32_t(img.W));
  put_be32(ihdr, uint32_t(img.H));
  ihdr.insert(ihdr.end(), {16, 0, 0, 0, 0});  // bit depth 16, colour type 0 (grey), deflate, filter 0, no interlace
  put_chunk(out, "IHDR", ihdr.data(), ihdr.size());
  put_chunk(out, "IDAT", z, std::size_t(zlen));
  std::free(z);
  put_chunk(out, "IEND", nullptr, 0);
  write_atomic(path, out);
}

void write_depth_png(const std::string& path, const Tensor& depth_hw, double scale) {
  if (!(scale > 0)) throw std::invalid_argument("write_depth_png: " + path + ": scale must be > 0");
  if (!(depth_hw.rank() == 2 || (depth_hw.rank() == 3 && depth_hw.dim(2) == 1)))
    throw std::invalid_argument("write_depth_png: " + path + ": expected an [H][W] tensor, got " +
                                shape_str(depth_hw.shape()));
  Tensor d = depth_hw.to(DType::F64);
  Image16 img;
  img.H = int(d.dim(0)), img.W = int(d.dim(1));
  img.px.resize(std::size_t(d.numel()));
  const double* v = d.data<double>();
  for (std::size_t i = 0; i < img.px.size(); ++i) {
    double q = std::floor(v[i] * scale);
    if (std::isnan(q) || q < 0) q = 0;
    if (q > 65535) q = 65535;
    img.px[i] = uint16_t(q);
  }
  write_png16(path, img);
}

}  // namespace mondi
