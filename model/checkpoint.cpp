#include "model/checkpoint.h"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "engine/crc32.h"
#include "engine/file_reader.h"
#include "engine/file_writer.h"

namespace mondi::model {

namespace {

constexpr char kMagic[8] = {'M', 'O', 'N', 'D', 'I', 'C', 'K', 'P'};
constexpr char kTrailer[8] = {'M', 'O', 'N', 'D', 'I', 'E', 'N', 'D'};
constexpr uint32_t kVersion = 1;
constexpr uint64_t kMaxFileBytes = uint64_t(16) << 30;  // largest checkpoint the reader accepts
constexpr uint32_t kMaxString = 1u << 24;                // longest name or metadata value
constexpr uint32_t kMaxEntries = 1u << 20;               // most metadata entries or tensors

struct Writer {
  std::string buf;
  void bytes(const void* p, std::size_t n) { buf.append(static_cast<const char*>(p), n); }
  template <class T> void pod(T v) { bytes(&v, sizeof v); }
  void str(const std::string& s) {
    pod(uint32_t(s.size()));
    bytes(s.data(), s.size());
  }
};

}  // namespace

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

// The file is the headers (held here, a few KiB) interleaved with the tensors' bytes, which are
// written from the tensors themselves: saving a checkpoint needs no second copy of the weights.
void save_checkpoint(const std::string& path, const Checkpoint& ckpt) {
  std::vector<Writer> heads(ckpt.tensors.size() + 2);
  std::vector<std::string_view> pieces;
  pieces.reserve(2 * ckpt.tensors.size() + 2);
  Writer& w = heads[0];
  w.bytes(kMagic, 8);
  w.pod(kVersion);
  w.pod(uint32_t(ckpt.meta.size()));
  for (auto& [k, v] : ckpt.meta) {
    w.str(k);
    w.str(v);
  }
  w.pod(uint32_t(ckpt.tensors.size()));
  pieces.push_back(w.buf);
  uint32_t total_crc = crc32(w.buf.data(), w.buf.size());
  for (std::size_t i = 0; i < ckpt.tensors.size(); ++i) {
    const auto& [name, t] = ckpt.tensors[i];
    Writer& h = heads[i + 1];
    h.str(name);
    h.pod(uint8_t(t.dtype() == DType::F32 ? 0 : 1));
    h.pod(uint8_t(t.rank()));
    for (int d = 0; d < t.rank(); ++d) h.pod(int64_t(t.dim(d)));
    h.pod(uint64_t(t.bytes()));
    h.pod(crc32(t.raw(), t.bytes()));
    const std::string_view data(static_cast<const char*>(t.raw()), t.bytes());
    total_crc = crc32(data.data(), data.size(), crc32(h.buf.data(), h.buf.size(), total_crc));
    pieces.push_back(h.buf);
    pieces.push_back(data);
  }
  Writer& tail = heads.back();
  tail.bytes(kTrailer, 8);
  tail.pod(total_crc);
  pieces.push_back(tail.buf);
  write_file_atomic(path, pieces, {.durable = true, .make_parents = true});
}

Checkpoint load_checkpoint(const std::string& path) {
  const std::string buf = read_file_bytes(path, kMaxFileBytes, "checkpoint");
  ByteReader r(buf, "checkpoint " + path);
  if (std::memcmp(r.take(8, "magic"), kMagic, 8) != 0) r.fail("not a mondi checkpoint (bad magic)");
  const uint32_t version = r.le<uint32_t>("version");
  if (version != kVersion) r.fail("unsupported version " + std::to_string(version));
  auto str = [&](const std::string& what) {
    const uint32_t n = r.le<uint32_t>(what);
    if (n > kMaxString) r.fail("corrupt length " + std::to_string(n) + " while reading " + what);
    return std::string(r.take(n, what), n);
  };
  Checkpoint c;
  const uint32_t n_meta = r.le<uint32_t>("metadata count");
  if (n_meta > kMaxEntries) r.fail("corrupt metadata count " + std::to_string(n_meta));
  for (uint32_t i = 0; i < n_meta; ++i) {
    std::string k = str("metadata key");
    c.meta[k] = str("metadata value of '" + k + "'");
  }
  const uint32_t n_t = r.le<uint32_t>("tensor count");
  if (n_t > kMaxEntries) r.fail("corrupt tensor count " + std::to_string(n_t));
  for (uint32_t i = 0; i < n_t; ++i) {
    std::string name = str("tensor name");
    const uint8_t dt = r.le<uint8_t>("dtype of " + name);
    const uint8_t rank = r.le<uint8_t>("rank of " + name);
    if (dt > 1 || rank > 8) r.fail("corrupt header of tensor '" + name + "'");
    Shape s;
    for (int k = 0; k < rank; ++k) s.push_back(r.le<int64_t>("shape of " + name));
    const uint64_t nbytes = r.le<uint64_t>("size of " + name);
    const uint32_t crc = r.le<uint32_t>("checksum of " + name);
    const DType dtype = dt == 0 ? DType::F32 : DType::F64;
    const uint64_t numel = checked_numel(s, r.remaining() / dtype_size(dtype), r.path(), "shape of tensor '" + name + "'");
    if (numel * dtype_size(dtype) != nbytes) r.fail("size of tensor '" + name + "' does not match its shape");
    const char* data = r.take(nbytes, "data of " + name);
    if (crc32(data, nbytes) != crc) r.fail("CRC mismatch in tensor '" + name + "' (file corrupted)");
    Tensor t = Tensor::empty(s, dtype);
    std::memcpy(t.raw(), data, nbytes);
    c.tensors.emplace_back(name, t);
  }
  const std::size_t body = r.pos();
  r.need(12, "trailer");
  uint32_t stored_crc;
  std::memcpy(&stored_crc, buf.data() + body + 8, 4);
  if (std::memcmp(buf.data() + body, kTrailer, 8) != 0 || stored_crc != crc32(buf.data(), body))
    r.fail("bad trailer (file corrupted or truncated)");
  if (r.remaining() != 12) r.fail("unexpected bytes after the trailer");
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
    const std::vector<double> v = t.to_vector();
    for (std::size_t k = 0; k < v.size(); ++k)
      if (!std::isfinite(v[k]))
        throw std::runtime_error("checkpoint " + source + ": tensor '" + name + "' holds a non-finite value (" +
                                 std::to_string(v[k]) + " at element " + std::to_string(k) + ")");
    p.var.impl()->value.copy_from(t);
  }
}

}  // namespace mondi::model
