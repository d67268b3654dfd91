#pragma once
// Reverse-mode automatic differentiation on a tape (Wengert list).
//
// Every op that has at least one input requiring a gradient (and runs outside a NoGrad scope)
// appends one record to the thread's tape, in creation order. backward(loss) seeds dL/dL = 1 and
// walks the tape in reverse; each record reads its output's gradient and ADDS its contribution to
// its inputs' gradients. Fan-in sums therefore happen in reverse creation order — one fixed order,
// so gradients are bitwise reproducible. Gradients accumulate across backward calls until zeroed.
//
// Writing an op (engine/ops_*.cpp):
//   Var my_op(const Var& x) {
//     Tensor y = ...forward...;
//     return record_op("my_op", y, {x}, [x, y](const Tensor& gy) {
//       if (x.requires_grad()) x.grad().add_(...);      // or a kernel that adds into x.grad()
//     });
//   }
// record_op only keeps the closure when a gradient is needed. Closures capture Vars/Tensors by value.
#include <functional>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "engine/tensor.h"

namespace mondi {

// Whether drop_rebuildable() frees values (default: yes). Remaking them costs a copy pass in backward
// (about 3% of a batch-1 training step at 448x576) and saves their memory (235 MiB there).
void set_remake_cheap_outputs(bool on);
bool remake_cheap_outputs();

struct VarImpl {
  Tensor value;
  Tensor grad;  // undefined until first written (parameters get an arena slice up front)
  bool requires_grad = false;
  std::string name;
  // For a recorded output that is cheap to recompute from inputs the reverse pass keeps alive anyway
  // (a concatenation, a nearest upsampling): recomputes it, bit for bit. See drop_rebuildable().
  std::function<Tensor()> rebuild;
};

class Var {
 public:
  Var() = default;
  explicit Var(Tensor value, bool requires_grad = false, std::string name = {});

  bool defined() const { return impl_ != nullptr; }
  // The value; one given up by drop_rebuildable() is recomputed on this first read after it.
  const Tensor& value() const { return remade_value(); }
  Tensor& value() { return remade_value(); }
  // Frees the value of a rebuildable output (see VarImpl::rebuild) when nothing else shares its storage;
  // an op calls it once its forward has read the value. Shape and dtype stay. A concatenation feeding a
  // convolution is then held only as the pieces it is made of, and remade when the convolution's backward
  // reads it. Returns whether the value was freed.
  bool drop_rebuildable() const {
    if (!impl_ || !impl_->rebuild || !impl_->value.sole_owner() || !remake_cheap_outputs()) return false;
    impl_->value.release_storage();
    return true;
  }
  // The gradient buffer, created as zeros (same shape/dtype as the value) on first access.
  Tensor& grad() const;
  // For a backward pass that writes every element of the gradient: the buffer, and in `fresh` whether it
  // was created just now, uninitialised (then the pass must overwrite every element instead of adding).
  Tensor& grad_for_write(bool& fresh) const;
  bool has_grad() const { return impl_->grad.defined(); }
  bool requires_grad() const { return impl_ && impl_->requires_grad; }
  const std::string& name() const { return impl_->name; }
  void set_name(std::string n) { impl_->name = std::move(n); }
  void zero_grad() const;

  const Shape& shape() const { return impl_->value.shape(); }
  int64_t dim(int i) const { return impl_->value.dim(i); }
  int64_t numel() const { return impl_->value.numel(); }
  DType dtype() const { return impl_->value.dtype(); }
  VarImpl* impl() const { return impl_.get(); }
  const std::shared_ptr<VarImpl>& shared() const { return impl_; }

 private:
  Tensor& remade_value() const {
    if (!impl_->value.defined() && impl_->rebuild) impl_->value = impl_->rebuild();
    return impl_->value;
  }
  std::shared_ptr<VarImpl> impl_;
};

// Constant input (no gradient).
inline Var constant(Tensor t) { return Var(std::move(t), false); }

// True while gradients are being recorded on this thread.
bool grad_enabled();

// RAII scope in which no op is recorded (teacher selection, monitor, validation).
class NoGrad {
 public:
  NoGrad();
  ~NoGrad();
  NoGrad(const NoGrad&) = delete;
  NoGrad& operator=(const NoGrad&) = delete;

 private:
  bool prev_;
};

using BackwardFn = std::function<void(const Tensor& grad_out)>;

// Wraps `value` as the op's output. When any input requires a gradient and recording is enabled,
// the output requires a gradient and `backward` is appended to the tape.
Var record_op(const char* op_name, Tensor value, std::initializer_list<Var> inputs, BackwardFn backward);
Var record_op(const char* op_name, Tensor value, const std::vector<Var>& inputs, BackwardFn backward);

// Reverse pass from a scalar (numel 1) `loss`, seeding dL/dloss = 1; or from any Var with an explicit
// seed gradient of its shape. Clears the tape afterwards.
void backward(const Var& loss);
void backward(const Var& output, const Tensor& seed);
// The same from several outputs at once, each with its seed.
void backward(const std::vector<Var>& outputs, const std::vector<Tensor>& seeds);

// A stretch of tape taken off this thread, so other passes can run (and backward) in between; the
// trainer records the pose network's forward, runs one student pass per sample, then puts the pose
// tape back and backpropagates into it.
struct TapeSegment;
std::shared_ptr<TapeSegment> take_tape();               // this thread's tape is empty afterwards
void put_tape(const std::shared_ptr<TapeSegment>& seg);  // the tape must be empty; `seg` is emptied

// Number of records on this thread's tape; clear_tape() drops them (e.g. after a no-backward forward).
std::size_t tape_size();
void clear_tape();
// Op names in tape order (debugging, tests).
std::vector<std::string> tape_op_names();

}  // namespace mondi
