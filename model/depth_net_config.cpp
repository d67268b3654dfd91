#include "model/depth_net_config.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace mondi::model {

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::LeakyReLU: return "leaky_relu";
    case Activation::ReLU: return "relu";
    case Activation::Linear: return "linear";
  }
  return "?";
}

Activation parse_activation(const std::string& s) {
  if (s == "leaky_relu") return Activation::LeakyReLU;
  if (s == "relu") return Activation::ReLU;
  if (s == "linear") return Activation::Linear;
  throw std::invalid_argument("unknown activation '" + s + "' (expected leaky_relu, relu or linear)");
}

Dataset parse_dataset(const std::string& s) {
  if (s == "void" || s == "VOID") return Dataset::VOID;
  if (s == "kitti" || s == "KITTI") return Dataset::KITTI;
  throw std::invalid_argument("unknown dataset '" + s + "' (expected void or kitti)");
}

bool DepthNetConfig::uses_backprojection(int level) const {
  return std::find(backprojection_levels.begin(), backprojection_levels.end(), level) != backprojection_levels.end();
}

bool DepthNetConfig::uses_depthwise_separable(int level) const {
  return std::find(depthwise_separable_levels.begin(), depthwise_separable_levels.end(), level) !=
         depthwise_separable_levels.end();
}

void DepthNetConfig::validate() const {
  auto bad = [](const std::string& key, const std::string& why) {
    throw std::invalid_argument("depth net config: " + key + ": " + why);
  };
  auto five_positive = [&](const std::vector<int>& v, const char* key) {
    if (v.size() != 5) bad(key, "needs 5 entries, got " + std::to_string(v.size()));
    for (int x : v)
      if (x < 1) bad(key, "entries must be >= 1");
  };
  five_positive(image_filters, "image_filters");
  five_positive(depth_filters, "depth_filters");
  five_positive(fused_filters, "fused_filters");
  five_positive(convs_per_level, "convs_per_level");
  five_positive(decoder_filters, "decoder_filters");
  for (int l : backprojection_levels)
    if (l < 1 || l > 5) bad("backprojection_levels", "levels are 1..5");
  for (int l : depthwise_separable_levels)
    if (l < 1 || l > 5) bad("depthwise_separable_levels", "levels are 1..5");
  if (min_pool_sizes.empty() && max_pool_sizes.empty()) bad("min_pool_sizes", "at least one pool is needed");
  for (int s : min_pool_sizes)
    if (s < 3 || s % 2 == 0) bad("min_pool_sizes", "sizes must be odd and >= 3");
  for (int s : max_pool_sizes)
    if (s < 3 || s % 2 == 0) bad("max_pool_sizes", "sizes must be odd and >= 3");
  if (s2d_filters < 1) bad("s2d_filters", "must be >= 1");
  if (s2d_convs < 1) bad("s2d_convs", "must be >= 1");
  if (!(min_depth > 0) || !(max_depth > min_depth)) bad("min_depth/max_depth", "need 0 < min_depth < max_depth");
  if (initializer != "xavier_normal" && initializer != "kaiming_normal")
    bad("initializer", "expected xavier_normal or kaiming_normal, got '" + initializer + "'");
}

namespace {

std::string join(const std::vector<int>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) s.push_back(',');
    s.append(std::to_string(v[i]));
  }
  return s;
}

std::vector<int> split_ints(const std::string& key, const std::string& s) {
  std::vector<int> out;
  if (s.empty()) return out;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(tok, &used);
    } catch (const std::exception&) {
      used = std::string::npos;
    }
    if (used != tok.size()) throw std::invalid_argument("depth net config: " + key + ": bad integer list '" + s + "'");
    out.push_back(v);
  }
  return out;
}

double parse_double(const std::string& key, const std::string& s) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = std::string::npos;
  }
  if (used != s.size()) throw std::invalid_argument("depth net config: " + key + ": bad number '" + s + "'");
  return v;
}

std::string fmt_double(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

}  // namespace

std::map<std::string, std::string> DepthNetConfig::to_kv() const {
  return {
      {"name", name},
      {"min_pool_sizes", join(min_pool_sizes)},
      {"max_pool_sizes", join(max_pool_sizes)},
      {"s2d_filters", std::to_string(s2d_filters)},
      {"s2d_convs", std::to_string(s2d_convs)},
      {"image_filters", join(image_filters)},
      {"depth_filters", join(depth_filters)},
      {"fused_filters", join(fused_filters)},
      {"convs_per_level", join(convs_per_level)},
      {"backprojection_levels", join(backprojection_levels)},
      {"depthwise_separable_levels", join(depthwise_separable_levels)},
      {"decoder_filters", join(decoder_filters)},
      {"min_depth", fmt_double(min_depth)},
      {"max_depth", fmt_double(max_depth)},
      {"activation", activation_name(activation)},
      {"leaky_slope", fmt_double(leaky_slope)},
      {"initializer", initializer},
      {"reference_intrinsics_bug", reference_intrinsics_bug ? "1" : "0"},
  };
}

DepthNetConfig DepthNetConfig::from_kv(const std::map<std::string, std::string>& kv, const DepthNetConfig& base) {
  DepthNetConfig c = base;
  for (const auto& [k, v] : kv) {
    if (k == "name") c.name = v;
    else if (k == "min_pool_sizes") c.min_pool_sizes = split_ints(k, v);
    else if (k == "max_pool_sizes") c.max_pool_sizes = split_ints(k, v);
    else if (k == "s2d_filters") c.s2d_filters = int(parse_double(k, v));
    else if (k == "s2d_convs") c.s2d_convs = int(parse_double(k, v));
    else if (k == "image_filters") c.image_filters = split_ints(k, v);
    else if (k == "depth_filters") c.depth_filters = split_ints(k, v);
    else if (k == "fused_filters") c.fused_filters = split_ints(k, v);
    else if (k == "convs_per_level") c.convs_per_level = split_ints(k, v);
    else if (k == "backprojection_levels") c.backprojection_levels = split_ints(k, v);
    else if (k == "depthwise_separable_levels") c.depthwise_separable_levels = split_ints(k, v);
    else if (k == "decoder_filters") c.decoder_filters = split_ints(k, v);
    else if (k == "min_depth") c.min_depth = parse_double(k, v);
    else if (k == "max_depth") c.max_depth = parse_double(k, v);
    else if (k == "activation") c.activation = parse_activation(v);
    else if (k == "leaky_slope") c.leaky_slope = parse_double(k, v);
    else if (k == "initializer") c.initializer = v;
    else if (k == "reference_intrinsics_bug") c.reference_intrinsics_bug = parse_double(k, v) != 0;
    else throw std::invalid_argument("depth net config: unknown key '" + k + "'");
  }
  c.validate();
  return c;
}

DepthNetConfig DepthNetConfig::student(Dataset d) {
  DepthNetConfig c;
  c.name = "student";
  if (d == Dataset::KITTI) {
    c.min_pool_sizes = {5, 7, 9, 11, 13};
    c.max_pool_sizes = {15, 17};
    c.min_depth = 1.5;
    c.max_depth = 100.0;
  }
  return c;
}

DepthNetConfig DepthNetConfig::kbnet(Dataset d) {
  DepthNetConfig c = student(d);
  c.name = "kbnet";
  c.convs_per_level = {1, 1, 1, 1, 1};
  c.depthwise_separable_levels = {};
  return c;
}

}  // namespace mondi::model
