#include "engine/png.h"

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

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

std::vector<uint8_t> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw png_error(path, std::filesystem::exists(path) ? "cannot open file" : "file not found");
  std::streamoff n = f.tellg();
  if (n < 0) throw png_error(path, "cannot read file");
  std::vector<uint8_t> buf(static_cast<std::size_t>(n));
  f.seekg(0);
  if (n > 0 && !f.read(reinterpret_cast<char*>(buf.data()), n)) throw png_error(path, "cannot read file");
  if (buf.size() < 8 || std::memcmp(buf.data(), kSignature, 8) != 0) throw png_error(path, "not a PNG file (bad signature)");
  return buf;
}

struct PngInfo {
  int W = 0, H = 0, C = 0;
  bool is16 = false;
};

PngInfo probe(const std::string& path, const std::vector<uint8_t>& buf) {
  PngInfo info;
  if (!stbi_info_from_memory(buf.data(), int(buf.size()), &info.W, &info.H, &info.C))
    throw png_error(path, std::string("corrupt PNG header (") + stbi_failure_reason() + ")");
  info.is16 = stbi_is_16_bit_from_memory(buf.data(), int(buf.size())) != 0;
  return info;
}

std::string describe(const PngInfo& i) {
  return std::to_string(i.is16 ? 16 : 8) + "-bit with " + std::to_string(i.C) + " channel" + (i.C == 1 ? "" : "s");
}

// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so readers
// never see a half-written file.
void write_atomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  static std::atomic<uint64_t> counter{0};
  std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw png_error(path, "cannot open for writing (temporary " + tmp + ")");
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    f.flush();
    if (!f) {
      f.close();
      std::remove(tmp.c_str());
      throw png_error(path, "write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw png_error(path, "cannot rename temporary file: " + ec.message());
  }
}

// CRC-32 (ISO 3309, polynomial 0xEDB88320 reflected), as PNG chunks require.
uint32_t crc32(const uint8_t* p, std::size_t n, uint32_t crc = 0xFFFFFFFFu) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return crc;
}

void put_be32(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(uint8_t(v >> s));
}

void put_chunk(std::vector<uint8_t>& out, const char type[4], const uint8_t* data, std::size_t n) {
  put_be32(out, uint32_t(n));
  std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  put_be32(out, crc32(out.data() + start, n + 4) ^ 0xFFFFFFFFu);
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

bool png_is_16bit(const std::string& path) {
  auto buf = read_file(path);
  return probe(path, buf).is16;
}

Image8 read_png8(const std::string& path, int channels) {
  if (channels < 1 || channels > 4) throw std::invalid_argument("read_png8: channels must be 1..4 (" + path + ")");
  auto buf = read_file(path);
  PngInfo info = probe(path, buf);
  if (info.is16) throw png_error(path, "expected an 8-bit PNG, got " + describe(info));
  int w = 0, h = 0, c = 0;
  stbi_uc* px = stbi_load_from_memory(buf.data(), int(buf.size()), &w, &h, &c, channels);
  if (!px) throw png_error(path, std::string("corrupt PNG (") + stbi_failure_reason() + ")");
  Image8 img;
  img.H = h, img.W = w, img.C = channels;
  img.px.assign(px, px + std::size_t(w) * h * channels);
  stbi_image_free(px);
  return img;
}

Image16 read_png16(const std::string& path) {
  auto buf = read_file(path);
  PngInfo info = probe(path, buf);
  if (!info.is16 || info.C != 1)
    throw png_error(path, "expected a 16-bit single-channel PNG, got " + describe(info));
  int w = 0, h = 0, c = 0;
  stbi_us* px = stbi_load_16_from_memory(buf.data(), int(buf.size()), &w, &h, &c, 1);
  if (!px) throw png_error(path, std::string("corrupt PNG (") + stbi_failure_reason() + ")");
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

Tensor read_depth_png(const std::string& path, double scale) {
  if (!(scale > 0)) throw std::invalid_argument("read_depth_png: " + path + ": scale must be > 0");
  Image16 img = read_png16(path);
  Tensor t = Tensor::empty({img.H, img.W}, DType::F32);
  float* d = t.data<float>();
  for (std::size_t i = 0; i < img.px.size(); ++i) d[i] = float(double(img.px[i]) / scale);
  return t;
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

Tensor read_rgb_png(const std::string& path) {
  Image8 img = read_png8(path, 3);
  Tensor t = Tensor::empty({img.H, img.W, 3}, DType::F32);
  float* d = t.data<float>();
  for (std::size_t i = 0; i < img.px.size(); ++i) d[i] = float(img.px[i]);
  return t;
}

}  // namespace mondi
