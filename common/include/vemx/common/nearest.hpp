#pragma once
// The names nearest to one that names nothing, for a refusal that says what was probably meant ("did you
// mean exploration.frontier.gain_scale?"): the trial settings, the shipped worlds. Header-only, standard
// library only.

#include <algorithm>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace vemx {

/// The edit distance between a and b: insertions, deletions, substitutions and swaps of two neighbouring
/// characters, each 1 (optimal string alignment).
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::size_t> before(m + 1), previous(m + 1), current(m + 1);
  for (std::size_t j = 0; j <= m; ++j) previous[j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    current[0] = i;
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t substitution = previous[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      current[j] = std::min({previous[j] + 1, current[j - 1] + 1, substitution});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) current[j] = std::min(current[j], before[j - 2] + 1);
    }
    before.swap(previous);
    previous.swap(current);
  }
  return previous[m];
}

/// The candidates nearest to `name`, at most `most` of them, nearest first (ties in the candidates' order);
/// none when none is close. A dotted name is also measured against the same number of trailing parts of a
/// longer candidate ("gain_scale" is 0 from "exploration.frontier.gain_scale"). Close: at most a third of
/// the length of the name's last part away (a typo is in a word, not in the path to it), and at least 2.
inline std::vector<std::string> nearest_names(std::string_view name, const std::vector<std::string>& candidates, std::size_t most = 3) {
  const std::size_t parts = std::size_t(std::count(name.begin(), name.end(), '.')) + 1;
  const std::size_t last_dot = name.rfind('.');
  const std::size_t last_part = last_dot == std::string_view::npos ? name.size() : name.size() - last_dot - 1;
  const std::size_t limit = std::max<std::size_t>(2, last_part / 3);
  std::vector<std::pair<std::size_t, std::size_t>> close;  // distance, candidate index
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const std::string_view candidate = candidates[i];
    std::size_t d = edit_distance(name, candidate);
    std::size_t dots = 0, start = candidate.size();
    while (start > 0 && dots < parts) {
      --start;
      if (candidate[start] == '.' && ++dots == parts) ++start;
    }
    if (dots == parts) d = std::min(d, edit_distance(name, candidate.substr(start)));
    if (d <= limit && d < name.size()) close.emplace_back(d, i);
  }
  std::stable_sort(close.begin(), close.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> out;
  for (std::size_t k = 0; k < close.size() && k < most; ++k) out.push_back(candidates[close[k].second]);
  return out;
}

/// "a", "a or b", "a, b or c".
inline std::string one_of(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out.append(i == 0 ? "" : i + 1 == names.size() ? " or " : ", ").append(names[i]);
  return out;
}

}  // namespace vemx
