#pragma once
// Smooth membrane (harmonic) interpolation: the depth u minimises the Dirichlet energy
//   E(u) = Σ_{p~q} w_pq (u_p − u_q)²   over 4-neighbour pairs p~q inside the image,
// with u_p = z_p fixed at the sparse points. Equivalently, at every free pixel
//   Σ_{q~p} w_pq (u_p − u_q) = 0   (discrete Laplace equation, natural Neumann condition at the
// image border), with w ≡ 1 for the harmonic teacher. The free pixels' system is symmetric positive
// definite (the grid is connected and has at least one fixed pixel) and is solved in double
// precision by conjugate gradients preconditioned with one symmetric multigrid V-cycle: 2×2-block
// aggregation with Galerkin coarse operators (A_c = PᵀAP, again a weighted grid Laplacian), one
// forward Gauss–Seidel sweep before and one backward sweep after the coarse correction, and a dense
// Cholesky solve on the coarsest grid (<= 256 nodes). Start x0 = 0; stopping rule
// ‖b − A u‖₂ <= tol · ‖b‖₂. Everything runs serially in a fixed order (deterministic).
#include <vector>

#include "engine/tensor.h"

namespace mondi::teachers {

struct HarmonicOptions {
  double tol = 1e-7;
  int max_iterations = 2000;
};

struct HarmonicStats {
  int iterations = 0;          // PCG iterations
  double relative_residual = 0;
  bool converged = false;
};

// Weighted membrane on an H×W grid: wx has H·(W−1) entries (edge (y,x)–(y,x+1) at y·(W−1)+x),
// wy has (H−1)·W entries (edge (y,x)–(y+1,x) at y·W+x), all > 0. fixed[i] != 0 marks Dirichlet
// pixels with values value[i]. Returns u (H·W).
std::vector<double> solve_membrane(int H, int W, const std::vector<double>& wx, const std::vector<double>& wy,
                                   const std::vector<uint8_t>& fixed, const std::vector<double>& value,
                                   const HarmonicOptions& opt, HarmonicStats* stats = nullptr);

Tensor harmonic_fill(const Tensor& sparse, const HarmonicOptions& opt, HarmonicStats* stats = nullptr);
Tensor harmonic_fill(const Tensor& sparse, const Tensor& image, const Tensor& K);

}  // namespace mondi::teachers
