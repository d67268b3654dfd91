#pragma once
// Sub-commands of the `mondi` program. Each tools/cmd_<name>.cpp defines one with
//   static mondi::cli::Register reg{"name", "one-line summary", run};
// (a fourth argument `true` marks a command that splits its work over the processes of an mpirun
// launch; the others refuse to run on more than one process).
// where run(args) receives the arguments after the sub-command name and returns the exit code.
// Every command must answer --help (see tools/flags.h) and report bad input as
// "mondi <cmd>: <message naming the file or flag>" with a non-zero exit.
#include <functional>
#include <string>
#include <vector>

namespace mondi::cli {

using Run = std::function<int(const std::vector<std::string>& args)>;

struct Command {
  std::string name, summary;
  Run run;
  bool distributed = false;  // splits its work over the processes of an mpirun launch
};

std::vector<Command>& registry();

struct Register {
  Register(std::string name, std::string summary, Run run, bool distributed = false) {
    registry().push_back({std::move(name), std::move(summary), std::move(run), distributed});
  }
};

}  // namespace mondi::cli
