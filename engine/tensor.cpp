#include "engine/tensor.h"

#include <cstring>
#include <sstream>
#include <stdexcept>

#include "engine/allocator.h"

namespace mondi {

const char* dtype_name(DType t) { return t == DType::F32 ? "float32" : "float64"; }

std::string shape_str(const Shape& s) {
  std::ostringstream os;
  os << '[';
  for (size_t i = 0; i < s.size(); ++i) os << (i ? "," : "") << s[i];
  os << ']';
  return os.str();
}

int64_t shape_numel(const Shape& s) {
  int64_t n = 1;
  for (int64_t d : s) {
    if (d < 0) throw std::invalid_argument("negative dimension in shape " + shape_str(s));
    n *= d;
  }
  return n;
}

Storage::Storage(std::size_t b) : ptr(pool_alloc(b)), bytes(b), owned(true) {}
Storage::Storage(void* external, std::size_t b) : ptr(external), bytes(b), owned(false) {}
Storage::~Storage() {
  if (owned) pool_free(ptr, bytes);
}

Tensor Tensor::empty(const Shape& shape, DType dt) {
  Tensor t;
  t.shape_ = shape;
  t.numel_ = shape_numel(shape);
  t.dtype_ = dt;
  t.storage_ = std::make_shared<Storage>(std::max<std::size_t>(1, t.bytes()));
  return t;
}

Tensor Tensor::zeros(const Shape& shape, DType dt) {
  Tensor t = empty(shape, dt);
  t.zero();
  return t;
}

Tensor Tensor::full(const Shape& shape, double v, DType dt) {
  Tensor t = empty(shape, dt);
  t.fill(v);
  return t;
}

Tensor Tensor::from(const Shape& shape, const std::vector<float>& v) {
  Tensor t = empty(shape, DType::F32);
  if (int64_t(v.size()) != t.numel())
    throw std::invalid_argument("Tensor::from: " + std::to_string(v.size()) + " values for shape " + shape_str(shape));
  std::memcpy(t.raw(), v.data(), t.bytes());
  return t;
}

Tensor Tensor::from(const Shape& shape, const std::vector<double>& v) {
  Tensor t = empty(shape, DType::F64);
  if (int64_t(v.size()) != t.numel())
    throw std::invalid_argument("Tensor::from: " + std::to_string(v.size()) + " values for shape " + shape_str(shape));
  std::memcpy(t.raw(), v.data(), t.bytes());
  return t;
}

Tensor Tensor::view_of(std::shared_ptr<Storage> storage, int64_t offset, const Shape& shape, DType dt) {
  Tensor t;
  t.storage_ = std::move(storage);
  t.offset_ = offset;
  t.shape_ = shape;
  t.numel_ = shape_numel(shape);
  t.dtype_ = dt;
  if (std::size_t(offset + t.numel_) * dtype_size(dt) > t.storage_->bytes)
    throw std::invalid_argument("Tensor::view_of: view " + shape_str(shape) + " exceeds its storage");
  return t;
}

int64_t Tensor::dim(int i) const {
  int r = rank();
  int j = i < 0 ? r + i : i;
  if (j < 0 || j >= r)
    throw std::out_of_range("Tensor::dim(" + std::to_string(i) + ") on shape " + shape_str(shape_));
  return shape_[j];
}

template <class T> T* Tensor::data() {
  if (dtype_ != dtype_of<T>())
    throw std::invalid_argument(std::string("Tensor::data: tensor is ") + dtype_name(dtype_) + ", asked for " +
                                dtype_name(dtype_of<T>()));
  return static_cast<T*>(raw());
}
template <class T> const T* Tensor::data() const { return const_cast<Tensor*>(this)->data<T>(); }
template float* Tensor::data<float>();
template double* Tensor::data<double>();
template const float* Tensor::data<float>() const;
template const double* Tensor::data<double>() const;

Tensor Tensor::reshape(const Shape& s) const {
  if (shape_numel(s) != numel_)
    throw std::invalid_argument("reshape: cannot view " + shape_str(shape_) + " as " + shape_str(s));
  Tensor t = *this;
  t.shape_ = s;
  return t;
}

Tensor Tensor::slice_view(int64_t offset, const Shape& s) const {
  if (offset < 0 || offset + shape_numel(s) > numel_)
    throw std::invalid_argument("slice_view: " + shape_str(s) + " at offset " + std::to_string(offset) +
                                " exceeds " + shape_str(shape_));
  return view_of(storage_, offset_ + offset, s, dtype_);
}

Tensor Tensor::clone() const {
  Tensor t = empty(shape_, dtype_);
  std::memcpy(t.raw(), raw(), bytes());
  return t;
}

Tensor Tensor::to(DType dt) const {
  if (dt == dtype_) return *this;
  Tensor t = empty(shape_, dt);
  t.copy_from(*this);
  return t;
}

void Tensor::fill(double v) {
  if (dtype_ == DType::F32) {
    float* p = data<float>();
    for (int64_t i = 0; i < numel_; ++i) p[i] = float(v);
  } else {
    double* p = data<double>();
    for (int64_t i = 0; i < numel_; ++i) p[i] = v;
  }
}

void Tensor::zero() { std::memset(raw(), 0, bytes()); }

void Tensor::copy_from(const Tensor& src) {
  check_same_shape(*this, src, "copy_from");
  if (src.dtype_ == dtype_) {
    std::memmove(raw(), src.raw(), bytes());
  } else if (dtype_ == DType::F32) {
    const double* s = src.data<double>();
    float* d = data<float>();
    for (int64_t i = 0; i < numel_; ++i) d[i] = float(s[i]);
  } else {
    const float* s = src.data<float>();
    double* d = data<double>();
    for (int64_t i = 0; i < numel_; ++i) d[i] = s[i];
  }
}

void Tensor::add_(const Tensor& src) {
  check_same_shape(*this, src, "add_");
  check_dtype(src, dtype_, "add_");
  if (dtype_ == DType::F32) {
    float* d = data<float>();
    const float* s = src.data<float>();
    for (int64_t i = 0; i < numel_; ++i) d[i] += s[i];
  } else {
    double* d = data<double>();
    const double* s = src.data<double>();
    for (int64_t i = 0; i < numel_; ++i) d[i] += s[i];
  }
}

double Tensor::at(std::initializer_list<int64_t> idx) const {
  if (int(idx.size()) != rank()) throw std::invalid_argument("Tensor::at: wrong number of indices for " + shape_str(shape_));
  int64_t off = 0, k = 0;
  for (int64_t i : idx) {
    if (i < 0 || i >= shape_[k]) throw std::out_of_range("Tensor::at: index out of range for " + shape_str(shape_));
    off = off * shape_[k] + i;
    ++k;
  }
  return dtype_ == DType::F32 ? double(data<float>()[off]) : data<double>()[off];
}

std::vector<double> Tensor::to_vector() const {
  std::vector<double> v(numel_);
  if (dtype_ == DType::F32) {
    const float* p = data<float>();
    for (int64_t i = 0; i < numel_; ++i) v[i] = p[i];
  } else {
    const double* p = data<double>();
    for (int64_t i = 0; i < numel_; ++i) v[i] = p[i];
  }
  return v;
}

void check_shape(const Tensor& t, const Shape& expected, const char* what) {
  if (t.shape() != expected)
    throw std::invalid_argument(std::string(what) + ": expected shape " + shape_str(expected) + ", got " +
                                shape_str(t.shape()));
}
void check_same_shape(const Tensor& a, const Tensor& b, const char* what) {
  if (a.shape() != b.shape())
    throw std::invalid_argument(std::string(what) + ": shapes differ, " + shape_str(a.shape()) + " vs " +
                                shape_str(b.shape()));
}
void check_dtype(const Tensor& t, DType dt, const char* what) {
  if (t.dtype() != dt)
    throw std::invalid_argument(std::string(what) + ": expected " + dtype_name(dt) + ", got " + dtype_name(t.dtype()));
}
void check_rank(const Tensor& t, int r, const char* what) {
  if (t.rank() != r)
    throw std::invalid_argument(std::string(what) + ": expected a rank-" + std::to_string(r) + " tensor, got shape " +
                                shape_str(t.shape()));
}

}  // namespace mondi
