// The `mondi` program: dispatches to the sub-commands registered by tools/cmd_*.cpp.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "engine/process_group.h"
#include "tools/command.h"
#include "tools/flags.h"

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
  mondi::ProcessGroup::init(&argc, &argv);
  mondi::ProcessGroup& pg = mondi::ProcessGroup::world();
  auto finish = [&](int rc) {
    pg.finalize();
    return rc;
  };
  if (argc < 2) {
    usage(stderr);
    return finish(2);
  }
  std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return finish(0);
  }
  for (auto& c : mondi::cli::registry()) {
    if (c.name != name) continue;
    if (pg.distributed() && !c.distributed) {
      if (pg.rank() == 0)
        std::fprintf(stderr, "mondi %s: runs as one process; of the commands only train, teachers and eval use "
                             "several (start it without mpirun)\n", name.c_str());
      return finish(2);
    }
    try {
      return finish(c.run(std::vector<std::string>(argv + 2, argv + argc)));
    } catch (const mondi::cli::UsageError& e) {
      // Every process parsed the same command line: rank 0 says it, all end together.
      if (pg.rank() == 0) std::fprintf(stderr, "mondi %s: %s\n", name.c_str(), e.what());
      return finish(2);
    } catch (const mondi::CollectiveError& e) {
      // Every process met the same error: rank 0 says it, all end together.
      if (pg.rank() == 0) std::fprintf(stderr, "mondi %s: %s\n", name.c_str(), e.what());
      return finish(1);
    } catch (const std::exception& e) {
      if (pg.distributed()) {
        // One process failed: name it and take the whole run down now (the others may be waiting on it).
        std::fprintf(stderr, "mondi %s: %s: %s\n", name.c_str(), pg.who().c_str(), e.what());
        pg.abort(1);
      }
      std::fprintf(stderr, "mondi %s: %s\n", name.c_str(), e.what());
      return finish(1);
    }
  }
  if (pg.rank() == 0) {
    std::fprintf(stderr, "mondi: unknown command '%s'\n\n", name.c_str());
    usage(stderr);
  }
  return finish(2);
}
