#pragma once
// Element-wise ops. Binary ops broadcast like NumPy over equal-rank shapes whose dims are equal or 1
// (e.g. [N,H,W,C] with [N,H,W,1] — over channels — or [1,H,W,C] — over batch — or [1,1,1,C]);
// the gradient of a broadcast input is the sum over its broadcast dims, in a fixed order.
#include "engine/autograd.h"

namespace mondi {

Var add(const Var& a, const Var& b);
Var sub(const Var& a, const Var& b);
Var mul(const Var& a, const Var& b);
Var div(const Var& a, const Var& b);  // a / b
Var add_scalar(const Var& a, double s);
Var mul_scalar(const Var& a, double s);
Var neg(const Var& a);
Var abs(const Var& a);       // d|a|/da = sign(a), 0 at a = 0
Var exp(const Var& a);
Var log(const Var& a);
Var sqrt(const Var& a);
Var square(const Var& a);
Var clamp(const Var& a, double lo, double hi);  // gradient 1 strictly inside (lo, hi), else 0
Var stop_gradient(const Var& a);                // same value, no gradient

inline Var operator+(const Var& a, const Var& b) { return add(a, b); }
inline Var operator-(const Var& a, const Var& b) { return sub(a, b); }
inline Var operator*(const Var& a, const Var& b) { return mul(a, b); }
inline Var operator/(const Var& a, const Var& b) { return div(a, b); }
inline Var operator*(const Var& a, double s) { return mul_scalar(a, s); }
inline Var operator*(double s, const Var& a) { return mul_scalar(a, s); }
inline Var operator+(const Var& a, double s) { return add_scalar(a, s); }

// Shape that a op(a, b) broadcast produces; throws naming `what` when incompatible.
Shape broadcast_shape(const Shape& a, const Shape& b, const char* what);

}  // namespace mondi
