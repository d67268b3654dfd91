#include "model/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace mondi::model {

namespace {

constexpr char kMagic[8] = {'M', 'O', 'N', 'D', 'I', 'C', 'K', 'P'};
constexpr char kTrailer[8] = {'M', 'O', 'N', 'D', 'I', 'E', 'N', 'D'};
constexpr uint32_t kVersion = 1;

// CRC-32 (IEEE, reflected polynomial 0xEDB88320) with slicing-by-8 tables: T[0] is the classic
// byte table, T[j][i] = (T[j-1][i] >> 8) ^ T[0][T[j-1][i] & 0xFF] advances a byte by j more zero bytes,
// so 8 input bytes are folded per step with 8 independent lookups.
using CrcTables = std::array<std::array<uint32_t, 256>, 8>;
const CrcTables& crc_tables() {
  static const CrcTables t = [] {
    CrcTables a{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      a[0][i] = c;
    }
    for (int j = 1; j < 8; ++j)
      for (uint32_t i = 0; i < 256; ++i) a[j][i] = (a[j - 1][i] >> 8) ^ a[0][a[j - 1][i] & 0xFF];
    return a;
  }();
  return t;
}

struct Writer {
  std::string buf;
  void bytes(const void* p, std::size_t n) { buf.append(static_cast<const char*>(p), n); }
  template <class T> void pod(T v) { bytes(&v, sizeof v); }
  void str(const std::string& s) {
    pod(uint32_t(s.size()));
    bytes(s.data(), s.size());
  }
};

struct Reader {
  const std::string& buf;
  const std::string& path;
  std::size_t pos = 0;
  void need(std::size_t n, const std::string& what) {
    if (pos + n > buf.size())
      throw std::runtime_error("checkpoint " + path + ": truncated while reading " + what + " (file has " +
                               std::to_string(buf.size()) + " bytes)");
  }
  template <class T> T pod(const std::string& what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, buf.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  std::string str(const std::string& what) {
    uint32_t n = pod<uint32_t>(what);
    if (n > (1u << 24)) throw std::runtime_error("checkpoint " + path + ": corrupt length while reading " + what);
    need(n, what);
    std::string s = buf.substr(pos, n);
    pos += n;
    return s;
  }
};

}  // namespace

uint32_t crc32(const void* data, std::size_t n, uint32_t crc) {
  const CrcTables& t = crc_tables();
  const uint8_t* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  std::size_t i = 0;
  static_assert(std::endian::native == std::endian::little, "the 8-byte fold reads little-endian words");
  for (; i + 8 <= n; i += 8) {
    uint32_t lo, hi;
    std::memcpy(&lo, p + i, 4);
    std::memcpy(&hi, p + i + 4, 4);
    lo ^= crc;
    crc = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFF] ^ t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
  }
  for (; i < n; ++i) crc = t[0][(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

void Checkpoint::add(const std::string& name, const Tensor& t) {
  for (auto& [n, v] : tensors)
    if (n == name) {
      v = t;
      return;
    }
  tensors.emplace_back(name, t);
}

bool Checkpoint::has(const std::string& name) const {
  for (auto& [n, v] : tensors)
    if (n == name) return true;
  return false;
}

const Tensor& Checkpoint::get(const std::string& name) const {
  for (auto& [n, v] : tensors)
    if (n == name) return v;
  throw std::runtime_error("checkpoint has no tensor '" + name + "'");
}

std::string Checkpoint::meta_or(const std::string& key, const std::string& fallback) const {
  auto it = meta.find(key);
  return it == meta.end() ? fallback : it->second;
}

void save_checkpoint(const std::string& path, const Checkpoint& ckpt) {
  Writer w;
  w.bytes(kMagic, 8);
  w.pod(kVersion);
  w.pod(uint32_t(ckpt.meta.size()));
  for (auto& [k, v] : ckpt.meta) {
    w.str(k);
    w.str(v);
  }
  w.pod(uint32_t(ckpt.tensors.size()));
  for (auto& [name, t] : ckpt.tensors) {
    w.str(name);
    w.pod(uint8_t(t.dtype() == DType::F32 ? 0 : 1));
    w.pod(uint8_t(t.rank()));
    for (int i = 0; i < t.rank(); ++i) w.pod(int64_t(t.dim(i)));
    w.pod(uint64_t(t.bytes()));
    w.pod(crc32(t.raw(), t.bytes()));
    w.bytes(t.raw(), t.bytes());
  }
  const uint32_t total_crc = crc32(w.buf.data(), w.buf.size());
  w.bytes(kTrailer, 8);
  w.pod(total_crc);

  namespace fs = std::filesystem;
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error("checkpoint " + path + ": cannot create " + tmp);
  std::size_t off = 0;
  while (off < w.buf.size()) {
    ssize_t k = ::write(fd, w.buf.data() + off, w.buf.size() - off);
    if (k <= 0) {
      ::close(fd);
      std::remove(tmp.c_str());
      throw std::runtime_error("checkpoint " + path + ": write failed (disk full?)");
    }
    off += std::size_t(k);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("checkpoint " + path + ": fsync/close failed");
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error("checkpoint " + path + ": rename failed: " + ec.message());
  }
}

Checkpoint load_checkpoint(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("checkpoint " + path + ": cannot open file");
  std::string buf((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  Reader r{buf, path};
  r.need(8, "magic");
  if (std::memcmp(buf.data(), kMagic, 8) != 0) throw std::runtime_error("checkpoint " + path + ": not a mondi checkpoint (bad magic)");
  r.pos = 8;
  const uint32_t version = r.pod<uint32_t>("version");
  if (version != kVersion)
    throw std::runtime_error("checkpoint " + path + ": unsupported version " + std::to_string(version));
  Checkpoint c;
  const uint32_t n_meta = r.pod<uint32_t>("metadata count");
  for (uint32_t i = 0; i < n_meta; ++i) {
    std::string k = r.str("metadata key");
    c.meta[k] = r.str("metadata value of '" + k + "'");
  }
  const uint32_t n_t = r.pod<uint32_t>("tensor count");
  for (uint32_t i = 0; i < n_t; ++i) {
    std::string name = r.str("tensor name");
    const uint8_t dt = r.pod<uint8_t>("dtype of " + name);
    const uint8_t rank = r.pod<uint8_t>("rank of " + name);
    if (dt > 1 || rank > 8) throw std::runtime_error("checkpoint " + path + ": corrupt header of tensor '" + name + "'");
    Shape s;
    for (int k = 0; k < rank; ++k) s.push_back(r.pod<int64_t>("shape of " + name));
    const uint64_t nbytes = r.pod<uint64_t>("size of " + name);
    const uint32_t crc = r.pod<uint32_t>("checksum of " + name);
    const DType dtype = dt == 0 ? DType::F32 : DType::F64;
    for (int64_t d : s)
      if (d < 0) throw std::runtime_error("checkpoint " + path + ": corrupt shape of tensor '" + name + "'");
    if (uint64_t(shape_numel(s)) * dtype_size(dtype) != nbytes)
      throw std::runtime_error("checkpoint " + path + ": size of tensor '" + name + "' does not match its shape");
    r.need(nbytes, "data of " + name);
    if (crc32(buf.data() + r.pos, nbytes) != crc)
      throw std::runtime_error("checkpoint " + path + ": CRC mismatch in tensor '" + name + "' (file corrupted)");
    Tensor t = Tensor::empty(s, dtype);
    std::memcpy(t.raw(), buf.data() + r.pos, nbytes);
    r.pos += nbytes;
    c.tensors.emplace_back(name, t);
  }
  const std::size_t body = r.pos;
  r.need(12, "trailer");
  if (std::memcmp(buf.data() + body, kTrailer, 8) != 0 ||
      [&] { uint32_t v; std::memcpy(&v, buf.data() + body + 8, 4); return v; }() != crc32(buf.data(), body))
    throw std::runtime_error("checkpoint " + path + ": bad trailer (file corrupted or truncated)");
  return c;
}

void add_params(Checkpoint& ckpt, const std::string& prefix, const ParamStore& ps) {
  for (auto& p : ps.params()) ckpt.add(prefix + p.name, p.var.value());
}

void load_params(const Checkpoint& ckpt, const std::string& prefix, ParamStore& ps, const std::string& source) {
  for (auto& p : ps.params()) {
    const std::string name = prefix + p.name;
    if (!ckpt.has(name)) throw std::runtime_error("checkpoint " + source + ": missing tensor '" + name + "'");
    const Tensor& t = ckpt.get(name);
    if (t.shape() != p.shape)
      throw std::runtime_error("checkpoint " + source + ": tensor '" + name + "' has shape " + shape_str(t.shape()) +
                               ", the model expects " + shape_str(p.shape));
    p.var.impl()->value.copy_from(t);
  }
}

}  // namespace mondi::model
