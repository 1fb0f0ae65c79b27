#pragma once
// `sindyrl simulate`: an open-loop run of the true simulator under actions read from a file,
// printed as CSV (%.17g) so an independent implementation of the benchmarks can be checked.

#include <array>
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace sindyrl {

struct SimulateOptions {
  std::string env;
  std::string actions_path;  // "-": standard input
  // The true state in state_names() order, else the seeded draw.
  std::optional<std::vector<double>> init;
  uint64_t seed = 0;
};

// Parses one finite decimal number (surrounding spaces allowed). On failure returns false and
// sets *why ("not a number", "out of range", "not finite").
bool ParseFiniteNumber(std::string_view text, double* value, std::string* why);

// "A,B,..." → names.size() finite numbers, names saying what each is in the message ("--init:
// expected two numbers THETA,THETADOT, got '1'"). Throws std::invalid_argument naming `field`.
std::vector<double> ParseValues(const std::string& text, const std::string& field,
                                const std::vector<std::string>& names);

// One action per line; a final newline is optional. Throws std::runtime_error
// "<path> line N: ..." for an unreadable file, an empty line or a bad number.
std::vector<double> ReadActions(const std::string& path);

// %.17g, the round-trip format of every CSV the client writes.
std::string FormatNumber(double value);

// Writes the header, one row per action and the final state's row (empty action). Throws on a
// bad environment or actions file.
void Simulate(const SimulateOptions& options, std::ostream& out);

}  // namespace sindyrl
