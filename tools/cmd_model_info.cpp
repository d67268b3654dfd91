// `mondi model-info`: per-block parameter table of the student, KBNet or PoseNet (docs/reference-behaviour.md §Parameters).
#include <cstdio>

#include "model/depth_net.h"
#include "model/param_table.h"
#include "model/posenet.h"
#include "tools/command.h"
#include "tools/flags.h"

namespace {

void print_params(const mondi::ParamStore& ps) {
  for (const auto& p : ps.params())
    std::printf("  %-72s %-18s %s\n", p.name.c_str(), mondi::shape_str(p.shape).c_str(),
                p.trainable ? "" : "(buffer)");
}

int run(const std::vector<std::string>& args) {
  using namespace mondi::model;
  mondi::cli::Flags f("mondi model-info", "Prints the per-block parameter table of a network.");
  std::string model, dataset;
  bool list = false, config = false;
  f.add_string("--model", "student | kbnet | posenet", &model, "student");
  f.add_string("--dataset", "void | kitti (pool sizes and depth range of the depth networks)", &dataset, "void");
  f.add_bool("--list_params", "also list every parameter with its HWIO shape", &list, false);
  f.add_bool("--config", "also print the configuration as key=value lines", &config, false);
  if (!f.parse(args)) return f.exit_code();
  if (model == "posenet") {
    PoseNet net;
    std::printf("%s", format_param_table("posenet (trainable parameters)", net.blocks()).c_str());
    std::printf("trainable parameters: %lld, buffers: %lld\n", (long long)net.params().trainable_numel(),
                (long long)(net.params().numel() - net.params().trainable_numel()));
    if (list) print_params(net.params());
    return 0;
  }
  Dataset d = parse_dataset(dataset);
  DepthNetConfig cfg;
  if (model == "student") cfg = DepthNetConfig::student(d);
  else if (model == "kbnet") cfg = DepthNetConfig::kbnet(d);
  else throw mondi::cli::UsageError("--model: expected student, kbnet or posenet, got '" + model + "'");
  DepthNet net(cfg);
  std::printf("%s", format_param_table(model + " (" + dataset + ")", net.blocks()).c_str());
  std::printf("trainable parameters: %lld\n", (long long)net.params().trainable_numel());
  if (config)
    for (const auto& [k, v] : cfg.to_kv()) std::printf("  %s=%s\n", k.c_str(), v.c_str());
  if (list) print_params(net.params());
  return 0;
}

mondi::cli::Register reg{"model-info", "per-block parameter table of student / kbnet / posenet", run};

}  // namespace
