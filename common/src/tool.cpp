#include "vemx/common/tool.hpp"

#include <iostream>

#include "vemx/common/errors.hpp"

namespace vemx::tool {

int run(const std::string& tool, CLI::App& app, int argc, char** argv, const std::function<int()>& body, const std::vector<ExitRule>& rules,
        int other_code) {
  auto usage = [&](const std::exception& e) {
    std::cerr << tool << ": " << e.what() << "\nRun with --help for usage.\n";
    return kExitUsage;
  };
  try {
    app.parse(argc, argv);
    return body();
  } catch (const CLI::Success& e) {  // --help and its kin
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
