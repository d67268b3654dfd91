#pragma once
// Per-block parameter tables (`mondi model-info`, tests): one row per block as declared, subtotals per
// module (the first two components of the block label, e.g. "encoder.calibrated_backprojection1")
// and per top-level part ("sparse_to_dense_pool", "encoder", "decoder").
#include <cstdint>
#include <string>
#include <vector>

#include "model/layers.h"

namespace mondi::model {

// Sum of the block counts whose label starts with `prefix` (whole dotted components).
int64_t block_params(const std::vector<BlockCount>& blocks, const std::string& prefix);
std::string format_param_table(const std::string& title, const std::vector<BlockCount>& blocks);

}  // namespace mondi::model
