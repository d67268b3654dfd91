#include "engine/image_file.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <stdexcept>

#include "engine/file_reader.h"
#include "engine/pnm.h"

namespace mondi {
namespace {

constexpr uint64_t kMaxFileBytes = uint64_t(512) << 20;  // as engine/png.cpp
constexpr unsigned char kPngSignature[4] = {0x89, 'P', 'N', 'G'};

enum class Container { Png, Pnm };

// Reads the whole file once and tells which decoder it needs.
Container sniff(const std::string& path, std::string* bytes) {
  *bytes = read_file_bytes(path, kMaxFileBytes, "image");
  const std::string& b = *bytes;
  if (b.size() >= 4 && std::equal(kPngSignature, kPngSignature + 4, reinterpret_cast<const unsigned char*>(b.data())))
    return Container::Png;
  if (looks_like_pnm(b)) return Container::Pnm;
  throw FormatError(path, "not a PNG, PGM or PPM file (unknown signature)");
}

}  // namespace

Image8 read_image8(const std::string& path, int channels) {
  std::string b;
  return sniff(path, &b) == Container::Png ? decode_png8(path, b, channels) : decode_pnm8(path, b, channels);
}

Image16 read_image16(const std::string& path) {
  std::string b;
  return sniff(path, &b) == Container::Png ? decode_png16(path, b) : decode_pnm16(path, b);
}

bool image_is_16bit(const std::string& path) {
  std::string b;
  return sniff(path, &b) == Container::Png ? png_is_16bit(path, b) : probe_pnm(path, b).is16();
}

bool has_image_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".png" || e == ".pgm" || e == ".ppm" || e == ".pnm";
}

Tensor read_depth_image(const std::string& path, double scale) {
  if (!(scale > 0)) throw std::invalid_argument("read_depth_image: " + path + ": scale must be > 0");
  Image16 img = read_image16(path);
  Tensor t = Tensor::empty({img.H, img.W}, DType::F32);
  float* d = t.data<float>();
  for (std::size_t i = 0; i < img.px.size(); ++i) d[i] = float(double(img.px[i]) / scale);
  return t;
}

Tensor read_rgb_image(const std::string& path) {
  Image8 img = read_image8(path, 3);
  Tensor t = Tensor::empty({img.H, img.W, 3}, DType::F32);
  float* d = t.data<float>();
  for (std::size_t i = 0; i < img.px.size(); ++i) d[i] = float(img.px[i]);
  return t;
}

}  // namespace mondi
