#pragma once
// One list of fields per config struct. A config struct declares its members (with their defaults and doc
// comments, the header being the spec) and, beside them, `static constexpr auto fields()`: a tuple of
// descriptors naming each settable member once, with its unit, a one-line doc and its valid range (or its
// choices, for an enum); a nested config appears as a `section`. Everything that used to repeat the members
// is derived from that list: dotted setting names and their text (flatten), range checks (check), and any
// serialisation (for_each). Cross-field rules (a < b) stay explicit in the struct's validate(), beside it.
//
//   struct FollowerConfig {
//     double lookahead_m = 0.35;
//     static constexpr auto fields() {
//       using S = FollowerConfig;
//       return std::tuple{fields::number("lookahead_m", &S::lookahead_m, "m", fields::positive(), "pure-pursuit lookahead")};
//     }
//   };
//
// Header-only and standard library only, so the lowest libraries (planner, memory) can use it.

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "vemx/common/errors.hpp"

namespace vemx::fields {

inline constexpr double inf = std::numeric_limits<double>::infinity();

/// The values a number may take: an interval whose ends are each open or closed; an infinite end bounds
/// nothing (a closed infinite end admits infinity itself; finite_only() refuses it). NaN is never in range.
/// The half-open shorthands below (positive, non_negative, at_least) are finite: no setting means anything
/// by an infinite time, distance or rate, and an infinity that got through would hang or overflow a trial.
struct Range {
  double lo = -inf, hi = inf;
  bool lo_open = false, hi_open = false;
  bool finite = false;
  const char* shown = nullptr;  ///< the interval as messages write it, where plain numbers would not say it
  const char* note = nullptr;   ///< appended to the message in parentheses, e.g. "0: no cap"
  /// The whole message for a value out of range, where the interval's words would not say it (a rule that
  /// names another field, a value admitted outside the interval): "must be 0 (never) or in [1, one week]".
  const char* said = nullptr;
  bool has_extra = false;  ///< `extra` is admitted too, outside the interval (or_value)
  double extra = 0;

  constexpr bool contains(double v) const {
    if (v != v) return false;  // NaN
    if (has_extra && v == extra) return true;
    if (finite && (v == inf || v == -inf)) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
  }
  constexpr bool bounded() const { return lo != -inf || hi != inf; }
  constexpr Range finite_only() const { return with(&Range::finite, true); }
  constexpr Range shown_as(const char* text) const { return with(&Range::shown, text); }
  constexpr Range with_note(const char* text) const { return with(&Range::note, text); }
  constexpr Range said_as(const char* text) const { return with(&Range::said, text); }
  /// `v` is valid too, outside the interval (e.g. 0 for "off"); the message should say so (said_as).
  constexpr Range or_value(double v) const { return with(&Range::has_extra, true).with(&Range::extra, v); }

 private:
  /// A copy with one member changed: the builders above.
  template <typename M>
  constexpr Range with(M Range::*member, M value) const {
    Range r = *this;
    r.*member = value;
    return r;
  }
};

constexpr Range any() { return {}; }
constexpr Range positive() { return {0, inf, true, false, true}; }             ///< (0, inf), finite
constexpr Range non_negative() { return {0, inf, false, false, true}; }        ///< [0, inf), finite
constexpr Range at_least(double lo) { return {lo, inf, false, false, true}; }  ///< [lo, inf), finite
constexpr Range closed(double lo, double hi) { return {lo, hi, false, false}; }
constexpr Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }
constexpr Range open(double lo, double hi) { return {lo, hi, true, true}; }

/// The parts appended in order (string building by appending only: GCC 12 warns falsely, -Wrestrict, on
/// `"text" + std::string(...)`).
template <typename... Parts>
std::string join(const Parts&... parts) {
  std::string out;
  (out.append(std::string_view(parts)), ...);
  return out;
}

/// A number as settings and messages write it: the shortest text that reads back exactly.
inline std::string format_number(double v) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, r.ptr);
}

/// The interval in mathematical notation: "(0, 1]", "[1, inf)".
inline std::string interval(const Range& r) {
  if (r.shown) return r.shown;
  return join(r.lo_open || r.lo == -inf ? "(" : "[", r.lo == -inf ? std::string("-inf") : format_number(r.lo), ", ",
              r.hi == inf ? std::string("inf") : format_number(r.hi), r.hi_open || r.hi == inf ? ")" : "]");
}

/// What a value out of `r` is told: "must be positive", "must not be negative", "must be at least 1",
/// "must be in (0, 100] Hz".
inline std::string requirement(const Range& r, std::string_view unit) {
  std::string text;
  if (r.said) {
    text = r.said;
  } else if (!r.bounded() && !r.shown) {
    text = r.finite ? "must be a finite number" : "may be any number";
  } else if (r.hi == inf && !r.shown && r.lo == 0) {
    text = r.lo_open ? "must be positive" : "must not be negative";
  } else if (r.hi == inf && !r.shown && !r.lo_open && r.lo != -inf) {
    text = join("must be at least ", format_number(r.lo));
  } else {
    text = join("must be in ", interval(r));
    if (!unit.empty()) text.append(" ").append(unit);
  }
  if (r.note) text.append(" (").append(r.note).append(")");
  return text;
}

/// One value of an enum and its name, for a choice field: `inline constexpr Choice<Mode> kModes[] = {...}`.
template <typename E>
struct Choice {
  E value;
  const char* name;
};

/// The name a choice list gives `value` ("?" when it names none): an enum's to_string, from its one list.
template <typename E, std::size_t N>
constexpr const char* name_of(const Choice<E> (&choices)[N], E value) {
  for (const Choice<E>& c : choices)
    if (c.value == value) return c.name;
  return "?";
}

/// The value a choice list names `name`; none when it names no such value.
template <typename E, std::size_t N>
constexpr std::optional<E> value_of(const Choice<E> (&choices)[N], std::string_view name) {
  for (const Choice<E>& c : choices)
    if (name == c.name) return c.value;
  return std::nullopt;
}

/// Whether `text` is a name as ROS 2 takes for topics, namespaces and frames: letters, digits, '_' and '/'.
/// Empty only where `may_be_empty`.
inline bool is_name(std::string_view text, bool may_be_empty) {
  if (text.empty()) return may_be_empty;
  for (char c : text)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '/')) return false;
  return true;
}

/// The member types number() takes: double and the integers.
template <typename T>
inline constexpr bool is_integer_v = std::is_same_v<T, int> || std::is_same_v<T, std::uint32_t> || std::is_same_v<T, std::uint64_t>;
template <typename T>
inline constexpr bool is_number_v = std::is_same_v<T, double> || is_integer_v<T>;

/// A member of struct S of type T (double, int, std::uint32_t, std::uint64_t, bool, std::string holding a
/// name, std::filesystem::path, or an enum with choices).
template <typename S, typename T>
struct Field {
  using Struct = S;
  using Type = T;
  const char* name;
  T S::*member;
  const char* unit;  ///< SI symbol ("s", "m", "Hz", "rad", "m/s", "rad/s"); empty for counts, ratios, flags, choices
  const char* doc;   ///< one line; the member's doc comment in the header is the full story
  Range range{};
  const Choice<T>* choices = nullptr;
  std::size_t choice_count = 0;
  bool may_be_empty = false;  ///< a name: whether "" is valid
};

/// A nested config struct C, member of S, with its own fields(): its settings are named "name.field".
template <typename S, typename C>
struct Section {
  using Struct = S;
  using Type = C;
  const char* name;
  C S::*member;
  const char* doc;
};

template <typename S, typename T>
constexpr Field<S, T> number(const char* name, T S::*member, const char* unit, Range range, const char* doc) {
  static_assert(is_number_v<T>, "number() is for double, int, std::uint32_t and std::uint64_t members");
  return {name, member, unit, doc, range};
}
template <typename S>
constexpr Field<S, bool> flag(const char* name, bool S::*member, const char* doc) {
  return {name, member, "", doc};
}
template <typename S, typename E, std::size_t N>
constexpr Field<S, E> choice(const char* name, E S::*member, const Choice<E> (&choices)[N], const char* doc) {
  static_assert(std::is_enum_v<E>, "choice() is for enum members");
  return {name, member, "", doc, {}, choices, N};
}
/// A std::string member holding a name (is_name()): a topic, a namespace, a frame.
template <typename S>
constexpr Field<S, std::string> name(const char* name, std::string S::*member, const char* doc, bool may_be_empty = false) {
  return {name, member, "", doc, {}, nullptr, 0, may_be_empty};
}
/// A std::filesystem::path member: any text, empty included (what empty means is the member's to say).
template <typename S>
constexpr Field<S, std::filesystem::path> path(const char* name, std::filesystem::path S::*member, const char* doc) {
  return {name, member, "", doc};
}
template <typename S, typename C>
constexpr Section<S, C> section(const char* name, C S::*member, const char* doc) {
  return {name, member, doc};
}

/// std::remove_cvref_t, which is C++20: this header is also read by memory's LibTorch files, which clang
/// compiles as C++17 (memory/CMakeLists.txt).
template <typename T>
using remove_cvref_t = std::remove_cv_t<std::remove_reference_t<T>>;

template <typename D>
struct is_section : std::false_type {};
template <typename S, typename C>
struct is_section<Section<S, C>> : std::true_type {};
template <typename D>
inline constexpr bool is_section_v = is_section<remove_cvref_t<D>>::value;

/// Calls f(descriptor) for each entry of S::fields(), in order (sections as sections, not entered).
template <typename S, typename F>
void for_each(F&& f) {
  std::apply([&](const auto&... d) { (f(d), ...); }, S::fields());
}

/// The name of a choice, or "?" for a value the list does not name.
template <typename S, typename E>
const char* choice_name(const Field<S, E>& field, E value) {
  for (std::size_t i = 0; i < field.choice_count; ++i)
    if (field.choices[i].value == value) return field.choices[i].name;
  return "?";
}

/// "double", "int" (any integer), "bool", "name", "path", or the choices: "paper|reference".
template <typename S, typename T>
std::string type_name(const Field<S, T>& field) {
  if constexpr (std::is_same_v<T, double>)
    return "double";
  else if constexpr (is_integer_v<T>)
    return "int";
  else if constexpr (std::is_same_v<T, bool>)
    return "bool";
  else if constexpr (std::is_same_v<T, std::string>)
    return "name";
  else if constexpr (std::is_same_v<T, std::filesystem::path>)
    return "path";
  else {
    std::string out;
    for (std::size_t i = 0; i < field.choice_count; ++i) out.append(i ? "|" : "").append(field.choices[i].name);
    return out;
  }
}

/// The value as text: "0.5", "12", "true", "paper", a path as it is.
template <typename S, typename T>
std::string to_text(const Field<S, T>& field, const S& s) {
  const T& v = s.*field.member;
  if constexpr (std::is_same_v<T, double>)
    return format_number(v);
  else if constexpr (is_integer_v<T>)
    return std::to_string(v);
  else if constexpr (std::is_same_v<T, bool>)
    return v ? "true" : "false";
  else if constexpr (std::is_same_v<T, std::string>)
    return v;
  else if constexpr (std::is_same_v<T, std::filesystem::path>)
    return v.string();
  else
    return choice_name(field, v);
}

/// Sets the value from text; throws vemx::InvalidArgument("NAME: 'TEXT' is not ...") when the text is no
/// value of the field's type, changing nothing. Does not check the range (see check()).
template <typename S, typename T>
void from_text(const Field<S, T>& field, S& s, std::string_view text, const std::string& name) {
  auto refuse = [&](const std::string& expected) { throw InvalidArgument(name, join("'", text, "' is not ", expected)); };
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if constexpr (is_number_v<T>) {
    T parsed{};
    const auto r = std::from_chars(first, last, parsed);
    if (r.ec != std::errc() || r.ptr != last)
      refuse(std::is_same_v<T, double> ? "a number" : std::is_same_v<T, int> ? "an integer" : "a non-negative integer");
    s.*field.member = parsed;
  } else if constexpr (std::is_same_v<T, bool>) {
    if (text != "true" && text != "false") refuse("true or false");
    s.*field.member = text == "true";
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!is_name(text, field.may_be_empty))
      refuse(field.may_be_empty ? "a name (letters, digits, '_' and '/')" : "a name (letters, digits, '_' and '/'; not empty)");
    s.*field.member = std::string(text);
  } else if constexpr (std::is_same_v<T, std::filesystem::path>) {
    s.*field.member = std::filesystem::path(text);
  } else {
    for (std::size_t i = 0; i < field.choice_count; ++i)
      if (text == field.choices[i].name) {
        s.*field.member = field.choices[i].value;
        return;
      }
    std::string expected;  // "a or b", "a, b or c"
    for (std::size_t i = 0; i < field.choice_count; ++i)
      expected.append(i == 0 ? "" : i + 1 == field.choice_count ? " or " : ", ").append(field.choices[i].name);
    refuse(expected);
  }
}

/// Whether the value is valid: in its range (numbers) or one of its choices (enums); any bool or path is.
template <typename S, typename T>
bool in_range(const Field<S, T>& field, const S& s) {
  if constexpr (is_number_v<T>)
    return field.range.contains(double(s.*field.member));  // a std::uint64_t beyond 2^53 rounds, far past any finite bound
  else if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, std::filesystem::path>)
    return true;
  else if constexpr (std::is_same_v<T, std::string>)
    return is_name(s.*field.member, field.may_be_empty);
  else
    return std::string_view(choice_name(field, s.*field.member)) != "?";
}

/// The message for a value out of range, without the name: "must be in (0, 1]"; "" for a bool or a path.
template <typename S, typename T>
std::string requirement(const Field<S, T>& field) {
  if constexpr (is_number_v<T>)
    return requirement(field.range, field.unit);
  else if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, std::filesystem::path>)
    return "";
  else if constexpr (std::is_same_v<T, std::string>)
    return field.may_be_empty ? "must be a name (letters, digits, '_' and '/')" : "must be a name (letters, digits, '_' and '/'; not empty)";
  else
    return join("must be one of ", type_name(field));
}

/// Checks every field of S::fields(), sections included, in list order; throws vemx::InvalidArgument
/// "PREFIXNAME: must be ..." for the first value out of range.
template <typename S>
void check(const S& s, const std::string& prefix = "") {
  for_each<S>([&](const auto& d) {
    if constexpr (is_section_v<decltype(d)>) {
      check(s.*d.member, join(prefix, d.name, "."));
    } else if (!in_range(d, s)) {
      throw InvalidArgument(join(prefix, d.name), requirement(d));
    }
  });
}

/// One setting of a root config R under its dotted name, type-erased: what a settings table needs.
template <typename R>
struct Setting {
  std::string name;  ///< "exploration.frontier.gain_scale"
  std::string type;  ///< type_name()
  std::string unit;
  std::string doc;
  std::string range;        ///< "(0, 1]" for a bounded number, "" otherwise
  std::string requirement;  ///< "must be in (0, 1]"; "" for a bool or a path
  Range bounds;             ///< a number's valid range; any() for a bool, a name, a path or a choice
  std::function<std::string(const R&)> get;
  std::function<void(R&, std::string_view)> set;  ///< throws as from_text, naming the dotted name
  std::function<bool(const R&)> valid;
};

namespace detail {
template <typename R, typename S, typename Access>
void flatten_into(std::vector<Setting<R>>& out, const std::string& prefix, Access access) {
  for_each<S>([&](const auto& d) {
    if constexpr (is_section_v<decltype(d)>) {
      using C = typename remove_cvref_t<decltype(d)>::Type;
      const auto member = d.member;
      flatten_into<R, C>(out, join(prefix, d.name, "."), [access, member](R& r) -> C& { return access(r).*member; });
    } else {
      using T = typename remove_cvref_t<decltype(d)>::Type;
      const auto field = d;
      Setting<R> s;
      s.name = join(prefix, field.name);
      s.type = type_name(field);
      s.unit = field.unit;
      s.doc = field.doc;
      if constexpr (is_number_v<T>) {
        if (field.range.bounded()) s.range = interval(field.range);
        s.requirement = requirement(field);
        s.bounds = field.range;
      } else if constexpr (!std::is_same_v<T, bool>) {
        s.requirement = requirement(field);
      }
      // The accessors take R& (the chain of member pointers is written once); reading a const root goes
      // through a copy-free const_cast that only reads.
      s.get = [access, field](const R& r) { return to_text(field, access(const_cast<R&>(r))); };
      s.set = [access, field, name = s.name](R& r, std::string_view text) { from_text(field, access(r), text, name); };
      s.valid = [access, field](const R& r) { return in_range(field, access(const_cast<R&>(r))); };
      out.push_back(std::move(s));
    }
  });
}
}  // namespace detail

/// Every field of R::fields() and of its sections, depth first in list order, under dotted names.
template <typename R>
std::vector<Setting<R>> flatten() {
  std::vector<Setting<R>> out;
  detail::flatten_into<R, R>(out, "", [](R& r) -> R& { return r; });
  return out;
}

/// The setting of flatten()'s table under its dotted name, or nullptr.
template <typename R>
const Setting<R>* find(const std::vector<Setting<R>>& settings, std::string_view name) {
  for (const Setting<R>& s : settings)
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace vemx::fields
