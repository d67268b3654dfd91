#pragma once
// NumPy .npy files (format 1.0/2.0/3.0): read any little-endian float/int array as a Tensor
// (float64 or float32), write float32/float64 tensors. Used for intrinsics (K.npy), focal-baseline
// files and test fixtures dumped by the PyTorch oracle scripts in tools/.
#include <string>

#include "engine/tensor.h"

namespace mondi {

// Reads `path`; integer and float dtypes are converted to `as`. Errors name the file.
Tensor load_npy(const std::string& path, DType as = DType::F32);
void save_npy(const std::string& path, const Tensor& t);

}  // namespace mondi
