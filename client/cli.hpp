#pragma once
// The command line of `sindyrl`: simulate, run, paper, sessions. Parsing is separate from running
// so the tests can check every usage error without a process.

#include <stdexcept>
#include <string>
#include <vector>

#include "paper/paper.hpp"
#include "runner.hpp"
#include "sessions.hpp"
#include "simulate.hpp"

namespace sindyrl {

// A command line that cannot be run; the message names the option.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CliCommand {
  enum class Kind { kPrint, kSimulate, kRun, kPaper, kSessions };
  Kind kind = Kind::kPrint;
  std::string text;  // kPrint: help or version, for stdout

  SimulateOptions simulate;

  RunOptions run;
  std::string run_out;  // --out DIR ("" none)
  bool run_json = false;

  PaperOptions paper;

  SessionsOptions sessions;
};

// args[0] is the program name. Throws UsageError.
CliCommand ParseCli(const std::vector<std::string>& args);

// main(): parse, run, map failures to exit codes (0 ok, 1 failed, 2 usage).
int RunCli(int argc, char** argv);

}  // namespace sindyrl
