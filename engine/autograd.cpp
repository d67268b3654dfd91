#include "engine/autograd.h"

#include <atomic>
#include <stdexcept>

#include "engine/op_profile.h"

namespace mondi {

struct TapeRecord {
  const char* op;
  std::shared_ptr<VarImpl> out;
  BackwardFn backward;
};

namespace {
using Record = TapeRecord;

thread_local std::vector<Record> g_tape;
thread_local bool g_grad_enabled = true;

Var record_impl(const char* op, Tensor value, const Var* inputs, std::size_t n, BackwardFn bw) {
  bool needs = false;
  if (g_grad_enabled)
    for (std::size_t i = 0; i < n; ++i) needs = needs || inputs[i].requires_grad();
  Var out(std::move(value), needs);
  if (needs) g_tape.push_back({op, out.shared(), std::move(bw)});
  return out;
}

}  // namespace

Var::Var(Tensor value, bool requires_grad, std::string name)
    : impl_(std::make_shared<VarImpl>(VarImpl{std::move(value), Tensor(), requires_grad, std::move(name), {}})) {}

Tensor& Var::grad() const {
  if (!impl_->grad.defined()) impl_->grad = Tensor::zeros(impl_->value.shape(), impl_->value.dtype());
  return impl_->grad;
}

Tensor& Var::grad_for_write(bool& fresh) const {
  fresh = !impl_->grad.defined();
  if (fresh) impl_->grad = Tensor::empty(impl_->value.shape(), impl_->value.dtype());
  return impl_->grad;
}

void Var::zero_grad() const {
  if (impl_->grad.defined()) impl_->grad.zero();
}

namespace {
std::atomic<bool> g_remake_cheap_outputs{true};
}  // namespace
void set_remake_cheap_outputs(bool on) { g_remake_cheap_outputs = on; }
bool remake_cheap_outputs() { return g_remake_cheap_outputs; }

bool grad_enabled() { return g_grad_enabled; }
NoGrad::NoGrad() : prev_(g_grad_enabled) { g_grad_enabled = false; }
NoGrad::~NoGrad() { g_grad_enabled = prev_; }

Var record_op(const char* op, Tensor value, std::initializer_list<Var> inputs, BackwardFn bw) {
  return record_impl(op, std::move(value), inputs.begin(), inputs.size(), std::move(bw));
}
Var record_op(const char* op, Tensor value, const std::vector<Var>& inputs, BackwardFn bw) {
  return record_impl(op, std::move(value), inputs.data(), inputs.size(), std::move(bw));
}

void backward(const Var& output, const Tensor& seed) { backward(std::vector<Var>{output}, std::vector<Tensor>{seed}); }

void backward(const std::vector<Var>& outputs, const std::vector<Tensor>& seeds) {
  if (outputs.size() != seeds.size()) throw std::invalid_argument("backward: one seed per output");
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const Var& output = outputs[i];
    if (!output.defined()) throw std::invalid_argument("backward: undefined Var");
    check_same_shape(output.value(), seeds[i], "backward seed");
    if (!output.requires_grad()) {
      clear_tape();
      throw std::invalid_argument("backward: the output does not depend on anything that requires a gradient");
    }
  }
  for (std::size_t i = 0; i < outputs.size(); ++i) outputs[i].grad().add_(seeds[i].to(outputs[i].dtype()));
  for (auto it = g_tape.rbegin(); it != g_tape.rend(); ++it) {
    const ProfileScope prof(it->op, ProfilePhase::Backward);
    // A record whose output never received a gradient contributes nothing.
    if (it->out->grad.defined()) {
      it->backward(it->out->grad);
      // An intermediate's gradient is complete once its producer has consumed it.
      it->out->grad = Tensor();
    }
    // No later step of the reverse pass reads this record: dropping its closure and its output frees
    // every tensor saved for it that no earlier record (or the caller) still holds, so the forward's
    // activations are released as the reverse pass walks past them instead of all at its end.
    it->backward = nullptr;
    it->out.reset();
  }
  clear_tape();
}

void backward(const Var& loss) {
  if (!loss.defined() || loss.numel() != 1)
    throw std::invalid_argument("backward: loss must be a scalar, got shape " +
                                (loss.defined() ? shape_str(loss.shape()) : std::string("(undefined)")));
  backward(loss, Tensor::full(loss.shape(), 1.0, loss.dtype()));
}

struct TapeSegment {
  std::vector<TapeRecord> records;
};

std::shared_ptr<TapeSegment> take_tape() {
  auto seg = std::make_shared<TapeSegment>();
  seg->records.swap(g_tape);
  return seg;
}

void put_tape(const std::shared_ptr<TapeSegment>& seg) {
  if (!g_tape.empty()) throw std::logic_error("put_tape: the tape is not empty");
  if (seg) g_tape.swap(seg->records);
}

std::size_t tape_size() { return g_tape.size(); }
void clear_tape() { g_tape.clear(); }
std::vector<std::string> tape_op_names() {
  std::vector<std::string> v;
  for (auto& r : g_tape) v.push_back(r.op);
  return v;
}

}  // namespace mondi
