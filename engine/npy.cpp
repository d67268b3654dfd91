#include "engine/npy.h"

#include <cstring>
#include <string>

#include "engine/file_reader.h"
#include "engine/file_writer.h"
#include <stdexcept>
#include <vector>

namespace mondi {
namespace {

constexpr uint64_t kMaxBytes = uint64_t(1) << 30;  // largest .npy file the reader accepts

std::runtime_error npy_error(const std::string& path, const std::string& what) {
  return std::runtime_error("npy: " + path + ": " + what);
}

// The header is a Python dict literal; we accept exactly the form numpy writes:
// {'descr': '<f4', 'fortran_order': False, 'shape': (3, 3), } (keys in any order, spaces free).
// Returns the raw text of the value of `key` ("" when absent or malformed).
std::string dict_value(const std::string& header, const std::string& key) {
  const auto k = header.find("'" + key + "'");
  if (k == std::string::npos) return {};
  const auto colon = header.find(':', k);
  if (colon == std::string::npos) return {};
  const auto start = header.find_first_not_of(' ', colon + 1);
  if (start == std::string::npos) return {};
  if (header[start] == '(') {
    const auto close = header.find(')', start);
    return close == std::string::npos ? std::string() : header.substr(start, close - start + 1);
  }
  if (header[start] == '\'') {
    const auto close = header.find('\'', start + 1);
    return close == std::string::npos ? std::string() : header.substr(start + 1, close - start - 1);
  }
  const auto end = header.find_first_of(",}", start);
  return end == std::string::npos ? std::string() : header.substr(start, end - start);
}

// "(a, b, c)", "(a,)" or "()" → dims; each a decimal ≤ 2^40, so no token can overflow.
Shape parse_shape(const std::string& text, const std::string& path) {
  if (text.size() < 2 || text.front() != '(' || text.back() != ')') throw FormatError(path, "malformed shape '" + text + "'");
  std::vector<std::string> toks(1);
  for (std::size_t i = 1; i + 1 < text.size(); ++i) {
    if (text[i] == ',') toks.emplace_back();
    else if (text[i] != ' ') toks.back() += text[i];
  }
  if (toks.back().empty()) toks.pop_back();  // "(3,)" and "()"
  Shape shape;
  for (const auto& d : toks) {
    if (d.empty() || d.size() > 13 || d.find_first_not_of("0123456789") != std::string::npos)
      throw FormatError(path, "bad dimension '" + d + "' in shape " + text);
    const int64_t v = std::stoll(d);
    if (v > (int64_t(1) << 40)) throw FormatError(path, "dimension " + d + " too large in shape " + text);
    shape.push_back(v);
  }
  return shape;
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
  const std::string buf = read_file_bytes(path, kMaxBytes, "npy");
  ByteReader r(buf, "npy: " + path);
  const char* magic = r.take(8, "magic");
  if (std::memcmp(magic, "\x93NUMPY", 6) != 0) r.fail("not a .npy file (bad magic)");
  uint32_t hlen = 0;
  if (magic[6] == 1) hlen = r.le<uint16_t>("header length");
  else if (magic[6] == 2 || magic[6] == 3) hlen = r.le<uint32_t>("header length");
  else r.fail("unsupported format version " + std::to_string(int(uint8_t(magic[6]))));
  if (hlen > (1u << 16)) r.fail("header of " + std::to_string(hlen) + " bytes is too large");
  const std::string header(r.take(hlen, "header"), hlen);
  if (header.find('\0') != std::string::npos) r.fail("binary data in the header");
  const std::string descr = dict_value(header, "descr");
  const std::string order = dict_value(header, "fortran_order");
  const std::string shp = dict_value(header, "shape");
  if (descr.empty() || shp.empty() || order.empty()) r.fail("malformed header");
  if (order == "True") r.fail("Fortran-ordered arrays are not supported");
  if (order != "False") r.fail("malformed fortran_order '" + order + "'");
  const std::size_t es = descr_size(descr);
  if (!es) r.fail("unsupported dtype '" + descr + "'");
  const Shape shape = parse_shape(shp, "npy: " + path);
  const uint64_t n = checked_numel(shape, kMaxBytes / es, "npy: " + path, "shape " + shp);
  if (n * es != r.remaining())
    r.fail("data holds " + std::to_string(r.remaining()) + " bytes, shape " + shp + " of " + descr + " needs " +
           std::to_string(n * es));
  const char* raw = r.take(n * es, "data");
  Tensor t = Tensor::empty(shape, as);
  if (as == DType::F32) convert_any(descr, raw, t.data<float>(), int64_t(n), path);
  else convert_any(descr, raw, t.data<double>(), int64_t(n), path);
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
  std::string bytes("\x93NUMPY\x01\x00", 8);
  const uint16_t hl = uint16_t(header.size());
  bytes += char(hl & 0xff);
  bytes += char(hl >> 8);
  bytes += header;
  bytes.append(static_cast<const char*>(t.raw()), t.bytes());
  write_file_atomic(path, bytes);
}

}  // namespace mondi
