// The `mondi` program: dispatches to the sub-commands registered by tools/cmd_*.cpp.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "tools/command.h"

namespace mondi::cli {
std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace mondi::cli

static void usage(FILE* out) {
  auto cmds = mondi::cli::registry();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.name < b.name; });
  std::fprintf(out,
               "usage: mondi <command> [flags]   (mondi <command> --help for its flags)\n\n"
               "Monitored Distillation for depth completion, on the CPU.\n\ncommands:\n");
  for (auto& c : cmds) std::fprintf(out, "  %-14s %s\n", c.name.c_str(), c.summary.c_str());
}

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  for (auto& c : mondi::cli::registry()) {
    if (c.name != name) continue;
    try {
      return c.run(std::vector<std::string>(argv + 2, argv + argc));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mondi %s: %s\n", name.c_str(), e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "mondi: unknown command '%s'\n\n", name.c_str());
  usage(stderr);
  return 2;
}
