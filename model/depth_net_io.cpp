#include "model/depth_net_io.h"

#include <stdexcept>

namespace mondi::model {

std::unique_ptr<DepthNet> depth_net_from_checkpoint(const Checkpoint& ck, const std::string& source) {
  std::map<std::string, std::string> kv;
  for (const auto& [k, v] : ck.meta)
    if (k.rfind("depth_net.", 0) == 0) kv[k.substr(10)] = v;
  if (kv.empty()) throw std::runtime_error("checkpoint " + source + ": has no depth-net configuration (depth_net.* metadata)");
  DepthNetConfig cfg;
  try {
    cfg = DepthNetConfig::from_kv(kv, DepthNetConfig{});
  } catch (const std::exception& e) {
    throw std::runtime_error("checkpoint " + source + ": " + e.what());
  }
  auto net = std::make_unique<DepthNet>(cfg);
  load_params(ck, "depth.", net->params(), source);
  return net;
}

std::unique_ptr<DepthNet> load_depth_net(const std::string& path) {
  return depth_net_from_checkpoint(load_checkpoint(path), path);
}

}  // namespace mondi::model
