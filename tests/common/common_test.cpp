// The common library: typed failures, the atomic file write, and the tools' exit codes.
#include <gtest/gtest.h>

#include <sys/resource.h>

#include <csignal>

#include <filesystem>
#include <fstream>

#include "vemx/common/atomic_file.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/common/tool.hpp"

using namespace vemx;
namespace fs = std::filesystem;

TEST(Errors, NameTheFieldAndStayCatchableAsTheStandardTypes) {
  try {
    require(false, "curiosity.ssim_threshold", "must be in (0, 1]");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "curiosity.ssim_threshold: must be in (0, 1]");
    const auto* typed = dynamic_cast<const InvalidArgument*>(&e);
    ASSERT_NE(typed, nullptr);
    EXPECT_EQ(typed->field(), "curiosity.ssim_threshold");
    EXPECT_EQ(typed->reason(), "must be in (0, 1]");
  }
  EXPECT_NO_THROW(require(true, "x", "never"));
  const IncompatibleModel incompatible("model", "a vae checkpoint cannot replace this trial's convlstm");
  EXPECT_NE(dynamic_cast<const InvalidArgument*>(&incompatible), nullptr);
  const NotFound missing("trial_id", "no trial 't000009'");
  EXPECT_STREQ(missing.what(), "trial_id: no trial 't000009'");
  EXPECT_EQ(missing.field(), "trial_id");
}

TEST(AtomicFile, ReplacesTheFileWholeAndLeavesNoTemporary) {
  const fs::path dir = fs::temp_directory_path() / "vemx_common_atomic_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path file = dir / "report.json";
  write_file_atomically(file, "first");
  write_file_atomically(file, std::string_view("sec\0nd", 6));
  std::ifstream in(file, std::ios::binary);
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  EXPECT_EQ(text, std::string("sec\0nd", 6));
  EXPECT_FALSE(fs::exists(dir / "report.json.tmp"));
  try {
    write_file_atomically(dir / "no_such_folder" / "x", "y");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no_such_folder"), std::string::npos) << e.what();
  }
  // A write that fails midway (here a file size limit; a full disk alike) leaves the old file and no
  // temporary one behind.
  rlimit before{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &before), 0);
  const auto previous = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = before;
  small.rlim_cur = 1000;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  EXPECT_THROW(write_file_atomically(file, std::string(5000, 'z')), std::runtime_error);
  ::setrlimit(RLIMIT_FSIZE, &before);
  std::signal(SIGXFSZ, previous);
  EXPECT_FALSE(fs::exists(dir / "report.json.tmp")) << "the half-written temporary is removed";
  std::ifstream again(file, std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(again), std::istreambuf_iterator<char>()), std::string("sec\0nd", 6));
  fs::remove_all(dir);
}

namespace {

struct Outcome {
  int code;
  std::string err;
};

/// Runs a tool with `args` and `body`; its own rule gives std::out_of_range exit code 5.
Outcome run_tool(std::vector<std::string> args, const std::function<int()>& body) {
  CLI::App app{"test tool"};
  int number = 0;
  app.add_option("--number", number)->check(CLI::Range(1, 9));
  args.insert(args.begin(), "tool");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  const int code = tool::run("vemx-test", app, int(argv.size()), argv.data(), body, {tool::exit_rule<std::out_of_range>(5, "own: ")});
  testing::internal::GetCapturedStdout();
  return {code, testing::internal::GetCapturedStderr()};
}

}  // namespace

TEST(Tool, TurnsEachKindOfFailureIntoItsExitCodeAndOneMessage) {
  EXPECT_EQ(run_tool({}, [] { return 7; }).code, 7) << "the body's own code";
  EXPECT_EQ(run_tool({"--help"}, [] { return 7; }).code, 0) << "help is not a failure";

  const Outcome parse = run_tool({"--number", "12"}, [] { return 7; });
  EXPECT_EQ(parse.code, tool::kExitUsage);
  EXPECT_NE(parse.err.find("vemx-test: --number"), std::string::npos) << parse.err;
  EXPECT_NE(parse.err.find("Run with --help for usage."), std::string::npos) << parse.err;

  const Outcome usage = run_tool({}, []() -> int { throw tool::UsageError("--out: required"); });
  EXPECT_EQ(usage.code, tool::kExitUsage);
  EXPECT_EQ(usage.err, "vemx-test: --out: required\nRun with --help for usage.\n");

  const Outcome invalid = run_tool({}, []() -> int { throw InvalidArgument("tick_hz", "must be in (0, 1000]"); });
  EXPECT_EQ(invalid.code, tool::kExitUsage);
  EXPECT_EQ(invalid.err, "vemx-test: tick_hz: must be in (0, 1000]\n");

  const Outcome own = run_tool({}, []() -> int { throw std::out_of_range("seven"); });
  EXPECT_EQ(own.code, 5) << "a tool's own rule comes before the defaults";
  EXPECT_EQ(own.err, "vemx-test: own: seven\n");

  const Outcome other = run_tool({}, []() -> int { throw std::runtime_error("disk full"); });
  EXPECT_EQ(other.code, tool::kExitFailure);
  EXPECT_EQ(other.err, "vemx-test: error: disk full\n");
}

TEST(Tool, EveryToolHasVersion) {
  testing::internal::CaptureStdout();
  CLI::App app{"test tool"};
  app.require_subcommand(1);  // as vemx: --version needs none
  app.add_subcommand("status");
  std::vector<std::string> args = {"tool", "--version"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  const int code = tool::run("vemx-test", app, int(argv.size()), argv.data(), [] { return 7; });
  EXPECT_EQ(code, 0);
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "vemx-test " + tool::version() + "\n");
  EXPECT_EQ(tool::version(), VEMX_PROJECT_VERSION) << "the CMake project's version";
}

TEST(Tool, AnUnsignedOptionRefusesWhatWouldWrapOrSaturate) {
  auto parse = [](const std::string& value) {
    CLI::App app{"test tool"};
    std::string seed;
    app.add_option("--seed", seed)->check(tool::unsigned_integer());
    std::vector<std::string> args = {"tool", "--seed", value};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    testing::internal::CaptureStderr();
    std::uint64_t got = 0;
    const int code = tool::run("vemx-test", app, int(argv.size()), argv.data(), [&] {
      got = tool::to_unsigned(seed);
      return 0;
    });
    return std::make_tuple(code, got, testing::internal::GetCapturedStderr());
  };
  EXPECT_EQ(parse("18446744073709551615"), std::make_tuple(0, std::uint64_t(18446744073709551615u), std::string()));
  EXPECT_EQ(parse("0"), std::make_tuple(0, std::uint64_t(0), std::string()));
  for (const std::string bad : {"-1", "99999999999999999999", "18446744073709551616", "+5", "0x10", "1e3", ""})
    EXPECT_EQ(parse(bad),
              std::make_tuple(2, std::uint64_t(0),
                              "vemx-test: --seed: '" + bad + "' is not an integer in [0, 18446744073709551615]\nRun with --help for usage.\n"))
        << bad;
}
