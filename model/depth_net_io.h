#pragma once
// Building a DepthNet from a checkpoint: the configuration comes from the "depth_net.<key>" metadata
// (written by the trainer and by tools/import_torch_checkpoint.py), the weights from "depth.<name>".
#include <memory>
#include <string>

#include "model/checkpoint.h"
#include "model/depth_net.h"

namespace mondi::model {

// Errors name the file: not a checkpoint, no depth-net configuration, missing / mis-shaped tensors.
std::unique_ptr<DepthNet> load_depth_net(const std::string& path);
std::unique_ptr<DepthNet> depth_net_from_checkpoint(const Checkpoint& ck, const std::string& source);

}  // namespace mondi::model
