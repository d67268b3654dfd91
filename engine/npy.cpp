#include "engine/npy.h"

#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace mondi {
namespace {

std::runtime_error npy_error(const std::string& path, const std::string& what) {
  return std::runtime_error("npy: " + path + ": " + what);
}

std::string dict_value(const std::string& header, const std::string& key) {
  auto k = header.find("'" + key + "'");
  if (k == std::string::npos) return {};
  auto colon = header.find(':', k);
  auto start = header.find_first_not_of(' ', colon + 1);
  if (header[start] == '(') return header.substr(start, header.find(')', start) - start + 1);
  if (header[start] == '\'') return header.substr(start + 1, header.find('\'', start + 1) - start - 1);
  auto end = header.find_first_of(",}", start);
  return header.substr(start, end - start);
}

template <class Src, class Dst> void convert(const char* src, Dst* dst, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    Src v;
    std::memcpy(&v, src + i * sizeof(Src), sizeof(Src));
    dst[i] = Dst(v);
  }
}

template <class Dst> void convert_any(const std::string& descr, const char* src, Dst* dst, int64_t n,
                                      const std::string& path) {
  if (descr == "<f4") convert<float>(src, dst, n);
  else if (descr == "<f8") convert<double>(src, dst, n);
  else if (descr == "<i4") convert<int32_t>(src, dst, n);
  else if (descr == "<i8") convert<int64_t>(src, dst, n);
  else if (descr == "<u2") convert<uint16_t>(src, dst, n);
  else if (descr == "<i2") convert<int16_t>(src, dst, n);
  else if (descr == "|u1") convert<uint8_t>(src, dst, n);
  else if (descr == "<u4") convert<uint32_t>(src, dst, n);
  else throw npy_error(path, "unsupported dtype '" + descr + "'");
}

std::size_t descr_size(const std::string& d) {
  if (d == "|u1") return 1;
  if (d == "<u2" || d == "<i2") return 2;
  if (d == "<f4" || d == "<i4" || d == "<u4") return 4;
  if (d == "<f8" || d == "<i8") return 8;
  return 0;
}

}  // namespace

Tensor load_npy(const std::string& path, DType as) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw npy_error(path, "cannot open file");
  char magic[8];
  if (!f.read(magic, 8) || std::memcmp(magic, "\x93NUMPY", 6) != 0) throw npy_error(path, "not a .npy file (bad magic)");
  uint32_t hlen = 0;
  if (magic[6] == 1) {
    uint8_t b[2];
    if (!f.read(reinterpret_cast<char*>(b), 2)) throw npy_error(path, "truncated header");
    hlen = b[0] | (b[1] << 8);
  } else if (magic[6] == 2 || magic[6] == 3) {
    uint8_t b[4];
    if (!f.read(reinterpret_cast<char*>(b), 4)) throw npy_error(path, "truncated header");
    hlen = b[0] | (b[1] << 8) | (b[2] << 16) | (uint32_t(b[3]) << 24);
  } else {
    throw npy_error(path, "unsupported format version " + std::to_string(int(magic[6])));
  }
  if (hlen > (1u << 20)) throw npy_error(path, "header too large");
  std::string header(hlen, '\0');
  if (!f.read(header.data(), hlen)) throw npy_error(path, "truncated header");
  std::string descr = dict_value(header, "descr");
  if (dict_value(header, "fortran_order") == "True") throw npy_error(path, "Fortran-ordered arrays are not supported");
  std::string shp = dict_value(header, "shape");
  if (descr.empty() || shp.empty()) throw npy_error(path, "malformed header");
  Shape shape;
  for (std::size_t i = 1; i < shp.size();) {
    std::size_t j = shp.find_first_of(",)", i);
    std::string tok = shp.substr(i, j - i);
    if (tok.find_first_not_of(' ') != std::string::npos) shape.push_back(std::stoll(tok));
    if (j == std::string::npos || shp[j] == ')') break;
    i = j + 1;
  }
  std::size_t es = descr_size(descr);
  if (!es) throw npy_error(path, "unsupported dtype '" + descr + "'");
  int64_t n = shape_numel(shape);
  std::vector<char> raw(std::size_t(n) * es);
  if (!f.read(raw.data(), std::streamsize(raw.size()))) throw npy_error(path, "truncated data (expected " +
                                                                         std::to_string(raw.size()) + " bytes)");
  Tensor t = Tensor::empty(shape, as);
  if (as == DType::F32) convert_any(descr, raw.data(), t.data<float>(), n, path);
  else convert_any(descr, raw.data(), t.data<double>(), n, path);
  return t;
}

void save_npy(const std::string& path, const Tensor& t) {
  std::string shp = "(";
  for (int i = 0; i < t.rank(); ++i) shp += std::to_string(t.dim(i)) + (t.rank() == 1 || i + 1 < t.rank() ? "," : "");
  shp += ")";
  std::string header = std::string("{'descr': '") + (t.dtype() == DType::F32 ? "<f4" : "<f8") +
                       "', 'fortran_order': False, 'shape': " + shp + ", }";
  std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::ofstream f(path, std::ios::binary);
  if (!f) throw npy_error(path, "cannot open for writing");
  f.write("\x93NUMPY\x01\x00", 8);
  uint16_t hl = uint16_t(header.size());
  char hb[2] = {char(hl & 0xff), char(hl >> 8)};
  f.write(hb, 2);
  f.write(header.data(), std::streamsize(header.size()));
  f.write(static_cast<const char*>(t.raw()), std::streamsize(t.bytes()));
  if (!f) throw npy_error(path, "write failed");
}

}  // namespace mondi
