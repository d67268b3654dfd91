#include "engine/ops_activation.h"

#include <cmath>

#include "engine/dispatch.h"
#include "engine/op_profile.h"

namespace mondi {

Var relu(const Var& x) {
  const ProfileScope prof("relu");
  Tensor y = unary_map(x.value(), [](auto v) { return v > 0 ? v : decltype(v)(0); });
  return record_op("relu", y, {x}, [x, y](const Tensor& g) {
    unary_backward(x, y, g, [](auto v, auto) { return v > 0 ? 1.0 : 0.0; });
  });
}

Var leaky_relu(const Var& x, double slope) {
  const ProfileScope prof("leaky_relu");
  Tensor y = unary_map(x.value(), [slope](auto v) { return v > 0 ? v : decltype(v)(slope) * v; });
  return record_op("leaky_relu", y, {x}, [x, y, slope](const Tensor& g) {
    unary_backward(x, y, g, [slope](auto v, auto) { return v > 0 ? 1.0 : slope; });
  });
}

Var sigmoid(const Var& x) {
  const ProfileScope prof("sigmoid");
  Tensor y = unary_map(x.value(), [](auto v) {
    using T = decltype(v);
    return T(1) / (T(1) + std::exp(-v));
  });
  return record_op("sigmoid", y, {x}, [x, y](const Tensor& g) {
    unary_backward(x, y, g, [](auto, auto s) { return s * (decltype(s)(1) - s); });
  });
}

}  // namespace mondi
