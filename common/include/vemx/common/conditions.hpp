#pragma once
// The experiment's conditions, the one list of them: their names (the protocol's, the CLI's, the reports'),
// the model architecture each needs and whether it learns. The trial loop maps them to its own enum
// (explorer::Condition, in this order); the server's Welcome and Status, vemx-explore's, the vemx CLI's and
// the experiment's options and refusals all read them from here.

#include <array>
#include <string>
#include <string_view>

namespace vemx {

struct ConditionSpec {
  std::string_view name;          ///< "lstm-inference"
  std::string_view architecture;  ///< the model it needs ("convlstm"); empty: none (frontier)
  bool learning = false;          ///< its memory learns during the trial (lstm-learning)
  /// It may attach to a server memory (PROTOCOL.md §5.7): the ConvLSTM conditions.
  bool takes_memory = false;
};

/// In the protocol's order (PROTOCOL.md §5.5).
inline constexpr std::array<ConditionSpec, 4> kConditionSpecs{{
    {"frontier", "", false, false},
    {"vae", "vae", false, false},
    {"lstm-inference", "convlstm", false, true},
    {"lstm-learning", "convlstm", true, true},
}};

/// The spec of a condition by name; nullptr for an unknown one.
inline const ConditionSpec* find_condition(std::string_view name) {
  for (const ConditionSpec& c : kConditionSpecs)
    if (c.name == name) return &c;
  return nullptr;
}

/// The names joined: "frontier, vae, lstm-inference, lstm-learning", or with `last` before the final one
/// ("frontier, vae, lstm-inference or lstm-learning"). `only_models`: the conditions with a model.
inline std::string condition_names(std::string_view separator = ", ", std::string_view last = ", ", bool only_models = false) {
  std::string out;
  std::size_t listed = 0, count = 0;
  for (const ConditionSpec& c : kConditionSpecs) count += !only_models || !c.architecture.empty();
  for (const ConditionSpec& c : kConditionSpecs) {
    if (only_models && c.architecture.empty()) continue;
    if (listed > 0) out += listed + 1 == count ? last : separator;
    out += c.name;
    ++listed;
  }
  return out;
}

}  // namespace vemx
