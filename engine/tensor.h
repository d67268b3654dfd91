#pragma once
// Dense, contiguous, row-major tensors of float32 or float64. Activations are NHWC
// ([N][H][W][C], channels fastest). Storage is 64-byte aligned, shared between views, and comes
// from the caching allocator (engine/allocator.h). float64 exists so gradient checks can run the
// very same op graph in double precision (ops dispatch float64 to their reference kernels).
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

namespace mondi {

enum class DType { F32, F64 };
const char* dtype_name(DType t);
inline std::size_t dtype_size(DType t) { return t == DType::F32 ? 4 : 8; }
template <class T> constexpr DType dtype_of();
template <> constexpr DType dtype_of<float>() { return DType::F32; }
template <> constexpr DType dtype_of<double>() { return DType::F64; }

using Shape = std::vector<int64_t>;
std::string shape_str(const Shape& s);
int64_t shape_numel(const Shape& s);

struct Storage {
  void* ptr = nullptr;
  std::size_t bytes = 0;
  bool owned = true;
  Storage(std::size_t bytes);
  Storage(void* external, std::size_t bytes);  // non-owning (e.g. a parameter arena slice)
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;
};

class Tensor {
 public:
  Tensor() = default;
  static Tensor empty(const Shape& shape, DType dt = DType::F32);  // uninitialised
  static Tensor zeros(const Shape& shape, DType dt = DType::F32);
  static Tensor full(const Shape& shape, double value, DType dt = DType::F32);
  static Tensor from(const Shape& shape, const std::vector<float>& values);
  static Tensor from(const Shape& shape, const std::vector<double>& values);
  // A view of `numel(shape)` elements starting `offset` elements into `storage`.
  static Tensor view_of(std::shared_ptr<Storage> storage, int64_t offset, const Shape& shape, DType dt);

  bool defined() const { return storage_ != nullptr; }
  DType dtype() const { return dtype_; }
  const Shape& shape() const { return shape_; }
  int rank() const { return int(shape_.size()); }
  int64_t dim(int i) const;  // negative i counts from the back
  int64_t numel() const { return numel_; }
  std::size_t bytes() const { return std::size_t(numel_) * dtype_size(dtype_); }

  template <class T> T* data();
  template <class T> const T* data() const;
  void* raw() { return static_cast<char*>(storage_->ptr) + offset_ * dtype_size(dtype_); }
  const void* raw() const { return static_cast<const char*>(storage_->ptr) + offset_ * dtype_size(dtype_); }

  Tensor reshape(const Shape& s) const;  // same storage; numel must match
  // A view of numel(s) elements starting `offset` elements into this tensor (same storage).
  Tensor slice_view(int64_t offset, const Shape& s) const;
  Tensor clone() const;
  Tensor to(DType dt) const;  // converting copy (or *this when already of that type)
  void fill(double v);
  void zero();
  void copy_from(const Tensor& src);  // same shape; converts dtype
  void add_(const Tensor& src);      // this += src, same shape and dtype
  double at(std::initializer_list<int64_t> idx) const;  // slow element read (tests, tools)
  std::vector<double> to_vector() const;

  bool same_storage(const Tensor& o) const { return storage_ == o.storage_; }
  // True when no other tensor (view or copy) shares this one's storage.
  bool sole_owner() const { return storage_ && storage_.use_count() == 1; }
  // Gives the storage up; shape and dtype stay, defined() becomes false.
  void release_storage() {
    storage_.reset();
    offset_ = 0;
  }

 private:
  std::shared_ptr<Storage> storage_;
  int64_t offset_ = 0;
  Shape shape_;
  int64_t numel_ = 0;
  DType dtype_ = DType::F32;
};

// Throws std::invalid_argument "<what>: expected <shape>, got <shape>" on mismatch.
void check_shape(const Tensor& t, const Shape& expected, const char* what);
void check_same_shape(const Tensor& a, const Tensor& b, const char* what);
void check_dtype(const Tensor& t, DType dt, const char* what);
void check_rank(const Tensor& t, int rank, const char* what);

}  // namespace mondi
