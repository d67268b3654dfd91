#pragma once
// The checkpoint file: an ordered archive of named tensors plus key=value metadata (model
// configuration, step, seed, ...). Written atomically (temporary file in the same folder, fsync,
// rename), so an interrupted write never replaces a good checkpoint. Every tensor carries a CRC32;
// a truncated or corrupted file fails to load with an error naming the file and the tensor.
// Layout (little-endian), documented in docs/checkpoint-format.md:
//   "MONDICKP" u32 version=1
//   u32 n_meta, n_meta × { u32 len, key bytes, u32 len, value bytes }
//   u32 n_tensors, n_tensors × { u32 len, name, u8 dtype (0 f32, 1 f64), u8 rank, i64 dims[rank],
//                                u64 n_bytes, u32 crc32(data), data }
//   "MONDIEND" u32 crc32(every byte before this trailer)
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "engine/parameters.h"
#include "engine/tensor.h"

namespace mondi::model {

struct Checkpoint {
  std::map<std::string, std::string> meta;
  std::vector<std::pair<std::string, Tensor>> tensors;  // in file order

  void add(const std::string& name, const Tensor& t);  // replaces a tensor of the same name
  bool has(const std::string& name) const;
  const Tensor& get(const std::string& name) const;  // throws naming the missing tensor
  std::string meta_or(const std::string& key, const std::string& fallback) const;
};

void save_checkpoint(const std::string& path, const Checkpoint& ckpt);
Checkpoint load_checkpoint(const std::string& path);

// Every entry of `ps` as "<prefix><name>" (parameters and buffers).
void add_params(Checkpoint& ckpt, const std::string& prefix, const ParamStore& ps);
// Copies "<prefix><name>" into every entry of `ps`; shapes must match exactly. Throws naming the
// checkpoint file (`source`) and the tensor on a missing name or a shape mismatch.
void load_params(const Checkpoint& ckpt, const std::string& prefix, ParamStore& ps, const std::string& source);

}  // namespace mondi::model
