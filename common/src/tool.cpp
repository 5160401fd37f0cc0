#include "vemx/common/tool.hpp"

#include <charconv>
#include <iostream>

#include "vemx/common/errors.hpp"

namespace vemx::tool {

std::string version() { return VEMX_VERSION; }

CLI::Validator unsigned_integer(std::uint64_t max) {
  return CLI::Validator(
      [max](std::string& text) -> std::string {
        std::uint64_t value = 0;
        const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
        const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
        if (digits && r.ec == std::errc() && r.ptr == text.data() + text.size() && value <= max) return "";
        return "'" + text + "' is not an integer in [0, " + std::to_string(max) + "]";
      },
      "UINT");
}

std::uint64_t to_unsigned(const std::string& text) {
  std::uint64_t value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size()) throw UsageError("'" + text + "' is not an unsigned integer");
  return value;
}

int run(const std::string& tool, CLI::App& app, int argc, char** argv, const std::function<int()>& body, const std::vector<ExitRule>& rules,
        int other_code) {
  auto usage = [&](const std::exception& e) {
    std::cerr << tool << ": " << e.what() << "\nRun with --help for usage.\n";
    return kExitUsage;
  };
  app.set_version_flag("--version", tool + " " + version(), "print the version and exit");
  try {
    app.parse(argc, argv);
    return body();
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return usage(e);
  } catch (const UsageError& e) {
    return usage(e);
  } catch (const std::exception& e) {
    for (const ExitRule& rule : rules)
      if (rule.matches(e)) {
        std::cerr << tool << ": " << rule.prefix << e.what() << "\n";
        return rule.code;
      }
    if (dynamic_cast<const InvalidArgument*>(&e)) {
      std::cerr << tool << ": " << e.what() << "\n";
      return kExitUsage;
    }
    std::cerr << tool << ": error: " << e.what() << "\n";
    return other_code;
  }
}

}  // namespace vemx::tool
