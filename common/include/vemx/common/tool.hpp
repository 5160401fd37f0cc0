#pragma once
// The command-line tools' main(): parse, run, and turn every failure into one message on stderr and an
// exit code, the same way in every tool (0 done, 1 failed, 2 a usage or input error; tools add their own).

#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace vemx::tool {

inline constexpr int kExitOk = 0, kExitFailure = 1, kExitUsage = 2;

/// A usage or input error the tool found itself ("--seed: ..."): exit 2, with a pointer to --help.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A tool's own rule: the exceptions it matches, their exit code, and the words before the message.
struct ExitRule {
  std::function<bool(const std::exception&)> matches;
  int code = kExitFailure;
  std::string prefix;
};

template <class E>
ExitRule exit_rule(int code, std::string prefix = "") {
  return {[](const std::exception& e) { return dynamic_cast<const E*>(&e) != nullptr; }, code, std::move(prefix)};
}

/// vemx's version, the CMake project's ("0.1.0"): what every tool's --version prints after its name.
std::string version();

/// A check for an option read as text into an unsigned integer: only decimal digits, and at most `max`
/// ("--seed: '-1' is not an integer in [0, 18446744073709551615]"). CLI11 would read "-1" into an unsigned
/// 64-bit integer as its largest value, and a number beyond it as that too.
CLI::Validator unsigned_integer(std::uint64_t max = UINT64_MAX);
/// The text such a check accepted, as a number.
std::uint64_t to_unsigned(const std::string& text);

/// Parses argv into `app`, then runs `body` and returns its exit code. Every tool gets --version ("TOOL
/// 0.1.0" on stdout, exit 0). Failures, as "TOOL: message" on stderr: --help prints the help and gives 0; a parse error or UsageError gives 2 and "Run with --help for
/// usage."; then `rules` in order; then vemx::InvalidArgument gives 2; any other std::exception gives
/// `other_code`, as "TOOL: error: message".
int run(const std::string& tool, CLI::App& app, int argc, char** argv, const std::function<int()>& body, const std::vector<ExitRule>& rules = {},
        int other_code = kExitFailure);

}  // namespace vemx::tool
