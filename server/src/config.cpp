#include "vemx/server/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <set>
#include <sstream>
#include <thread>

#include "vemx/common/robot_kinds.hpp"
#include "vemx/common/shipped_data.hpp"
#include "vemx/explorer/settings.hpp"
#include "vemx/fields/fields.hpp"
#include "vemx/ros2_backend/ros2_robot.hpp"

namespace vemx::server {

namespace {

std::string where(const std::filesystem::path& file, const YAML::Node& node) { return file.string() + ":" + std::to_string(node.Mark().line + 1); }

template <typename T>
T scalar(const std::filesystem::path& file, const std::string& field, const YAML::Node& node) {
  if (!node.IsScalar()) throw ConfigError(where(file, node) + ": " + field + ": must be a single value");
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(where(file, node) + ": " + field + ": '" + node.Scalar() + "' has the wrong type");
  }
}

/// A field of ServerConfig::fields() under its YAML key: sets it from `node` (a single value of the field's
/// type, read as yaml-cpp reads it) and says true; false for a key no field has.
bool read_field(const std::filesystem::path& file, const std::string& key, const YAML::Node& node, ServerConfig& config) {
  bool found = false;
  fields::for_each<ServerConfig>([&](const auto& d) {
    using T = typename fields::remove_cvref_t<decltype(d)>::Type;
    if (found || key != d.name) return;
    if constexpr (std::is_same_v<T, std::filesystem::path>)
      config.*d.member = scalar<std::string>(file, key, node);
    else
      config.*d.member = scalar<T>(file, key, node);
    found = true;
  });
  return found;
}

/// Throws ConfigError "NAME: REQUIREMENT" of the field of `member` (its name and text from fields()) unless
/// `ok`: a rule between fields, told as the field's own range is.
template <typename T>
void require_field(bool ok, T ServerConfig::*member) {
  if (ok) return;
  fields::for_each<ServerConfig>([&](const auto& d) {
    if constexpr (std::is_same_v<typename fields::remove_cvref_t<decltype(d)>::Type, T>)
      if (d.member == member) throw ConfigError(fields::join(d.name, ": ", fields::requirement(d)));
  });
  throw std::logic_error("require_field: a member that is not in ServerConfig::fields()");
}

/// trial: nested maps -> dotted settings of explorer::TrialConfig.
void apply_trial(const std::filesystem::path& file, const std::string& prefix, const YAML::Node& node, ServerConfig& config,
                 std::set<std::string>& given) {
  if (!node.IsMap()) throw ConfigError(where(file, node) + ": " + prefix + ": must be a map");
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    const std::string name = prefix.empty() ? key : prefix + "." + key;
    if (entry.second.IsMap()) {
      apply_trial(file, name, entry.second, config, given);
    } else if (name == "minutes") {
      config.default_minutes = scalar<double>(file, "trial.minutes", entry.second);
    } else {
      try {
        explorer::apply_setting(config.trial, name, scalar<std::string>(file, "trial." + name, entry.second));
        given.insert(name);
      } catch (const std::invalid_argument& e) {
        throw ConfigError(where(file, entry.second) + ": trial." + e.what());
      }
    }
  }
}

/// robot: nested maps -> dotted settings of ros2::Ros2Config (a ros2 robot's; StartTrial's robot.NAME options).
void apply_ros2(const std::filesystem::path& file, const std::string& prefix, const YAML::Node& node, ServerConfig& config) {
  if (!node.IsMap()) throw ConfigError(where(file, node) + ": robot" + (prefix.empty() ? "" : "." + prefix) + ": must be a map");
  static const auto settings = fields::flatten<ros2::Ros2Config>();
  for (const auto& entry : node) {
    const std::string name = (prefix.empty() ? "" : prefix + ".") + entry.first.as<std::string>();
    if (entry.second.IsMap()) {
      apply_ros2(file, name, entry.second, config);
      continue;
    }
    const auto* it = fields::find(settings, name);
    if (it == nullptr) throw ConfigError(where(file, entry.first) + ": robot." + name + ": no such field");
    try {
      it->set(config.ros2_robot, scalar<std::string>(file, "robot." + name, entry.second));
    } catch (const InvalidArgument& e) {
      throw ConfigError(where(file, entry.second) + ": robot." + name + ": " + e.reason());
    }
  }
}

/// A setting's YAML comment, from its field list: "Hz, in (0, 100]: replans per second".
template <typename Setting>
std::string describe(const Setting& s) {
  std::string out = s.type == "double" ? "" : s.type;
  auto add = [&](const std::string& part) {
    if (part.empty()) return;
    out += (out.empty() ? "" : ", ") + part;
  };
  const bool choices = s.type.find('|') != std::string::npos;
  if (s.type == "name") return std::string(s.requirement.find("not empty") == std::string::npos ? "name, may be empty: " : "name: ") + s.doc;
  if (s.requirement.rfind("must be in ", 0) != 0) add(s.unit);  // a bounded range names its unit itself ("in [0.01, 1] m")
  if (!choices) {
    std::string r = s.requirement;  // "must be in (0, 1]" -> "in (0, 1]", "must not be negative" -> "not negative"
    if (r.rfind("must be ", 0) == 0)
      r = r.substr(8);
    else if (r.rfind("must not be ", 0) == 0)
      r = std::string("not ").append(r.substr(12));
    add(r);
  }
  return out.empty() ? s.doc : out + ": " + s.doc;
}

/// Dotted settings as nested YAML maps at `depth` (1: under a top-level key), in list order, each with its
/// value and its comment.
template <typename Settings, typename Value>
void write_nested(std::ostream& out, std::size_t depth, const Settings& settings, Value value) {
  std::vector<std::string> open;
  for (const auto& s : settings) {
    std::vector<std::string> parts;
    std::stringstream ss(s.name);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    std::size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) ++common;
    open.resize(common);
    for (std::size_t i = common; i + 1 < parts.size(); ++i) {
      out << std::string(2 * (i + depth), ' ') << parts[i] << ":\n";
      open.push_back(parts[i]);
    }
    const std::string v = value(s.name);
    out << std::string(2 * (parts.size() - 1 + depth), ' ') << parts.back() << ": " << (v.empty() ? "\"\"" : v) << "   # " << describe(s) << "\n";
  }
}

}  // namespace

std::filesystem::path shipped_models_dir() { return shipped_data("models", VEMX_SHIPPED_MODELS_DIR); }

void set_listen(ServerConfig& config, const std::string& address, const std::string& field) {
  const auto colon = address.rfind(':');
  int port = -1;
  if (colon != std::string::npos && colon > 0) {
    const char* first = address.data() + colon + 1;
    const char* last = address.data() + address.size();
    const auto r = std::from_chars(first, last, port);
    if (r.ec != std::errc() || r.ptr != last || first == last) port = -1;
  }
  if (port < 0 || port > 65535) throw ConfigError(field + ": '" + address + "' is not HOST:PORT with a port in [0, 65535]");
  config.listen_host = address.substr(0, colon);
  if (config.listen_host.size() > 2 && config.listen_host.front() == '[' && config.listen_host.back() == ']')
    config.listen_host = config.listen_host.substr(1, config.listen_host.size() - 2);  // [::1]:7878
  config.listen_port = port;
}

ServerConfig load_server_config(const std::filesystem::path& file) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw ConfigError(file.string() + ": cannot be read");
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  ServerConfig config;
  if (root.IsNull()) return config;
  if (!root.IsMap()) throw ConfigError(file.string() + ": the config must be a map of fields");
  for (const auto& entry : root) {
    const std::string key = entry.first.as<std::string>();
    const YAML::Node& v = entry.second;
    if (key == "listen") {
      try {
        set_listen(config, scalar<std::string>(file, key, v));
      } catch (const ConfigError& e) {
        throw ConfigError(where(file, v) + ": " + e.what());
      }
    } else if (read_field(file, key, v, config)) {
      // a plain field, of ServerConfig::fields()
    } else if (key == "trial") {
      std::set<std::string> given;
      apply_trial(file, "", v, config, given);
      explorer::apply_threshold_override(config.trial, given);
    } else if (key == "robots") {
      if (!v.IsSequence()) throw ConfigError(where(file, v) + ": robots: must be a list, e.g. [" + robot_kind_names() + "]");
      config.robots.clear();
      for (const auto& item : v) config.robots.push_back(scalar<std::string>(file, "robots", item));
    } else if (key == "robot") {
      apply_ros2(file, "", v, config);
    } else {
      throw ConfigError(where(file, entry.first) + ": " + key + ": no such field");
    }
  }
  try {
    validate(config);
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + e.what());
  }
  return config;
}

void validate(const ServerConfig& c) {
  auto require = [](bool ok, const std::string& message) {
    if (!ok) throw ConfigError(message);
  };
  try {
    fields::check(c);  // every range of ServerConfig::fields(), in list order
  } catch (const InvalidArgument& e) {
    throw ConfigError(e.what());
  }
  require(c.default_minutes > 0 && c.default_minutes <= c.max_minutes, "trial.minutes: must be in (0, max_minutes]");
  require_field(std::uint64_t(c.chunk_bytes) + 1024 <= c.max_frame_bytes, &ServerConfig::chunk_bytes);  // no wrap near 4 GiB
  require_field(c.max_connections_before_hello <= c.max_connections, &ServerConfig::max_connections_before_hello);
  require(c.tls_cert_file.empty() == c.tls_key_file.empty(),
          c.tls_cert_file.empty() ? "tls_cert_file: tls_key_file is given without it" : "tls_key_file: tls_cert_file is given without it");
  require(!c.robots.empty(), "robots: must name at least one of " + robot_kind_names());
  for (std::size_t i = 0; i < c.robots.size(); ++i) {
    require(is_robot_kind(c.robots[i]), "robots: '" + c.robots[i] + "' is not " + robot_kind_names(", ", " or "));
    require(std::find(c.robots.begin(), c.robots.begin() + std::ptrdiff_t(i), c.robots[i]) == c.robots.begin() + std::ptrdiff_t(i),
            "robots: '" + c.robots[i] + "' appears twice");
  }
  try {
    ros2::validate(c.ros2_robot);
  } catch (const InvalidArgument& e) {
    throw ConfigError(std::string("robot.") + e.what());
  }
  try {
    explorer::TrialConfig trial = c.trial;
    trial.duration_s = c.default_minutes * 60.0;
    explorer::validate(trial);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string("trial.") + e.what());
  }
}

std::string to_yaml(const ServerConfig& c) {
  std::ostringstream out;
  const bool v6 = c.listen_host.find(':') != std::string::npos;
  out << "# vemx-server configuration: every tunable with its value. Flags override this file.\n"
      << "# Each trial setting's comment gives its type (double unless named), unit and valid range.\n"
      << "listen: \"" << (v6 ? "[" + c.listen_host + "]" : c.listen_host) << ":" << c.listen_port << "\"\n";
  fields::for_each<ServerConfig>([&](const auto& d) {
    using T = typename fields::remove_cvref_t<decltype(d)>::Type;
    const std::string v = fields::to_text(d, c);
    out << d.name << ": " << (std::is_same_v<T, std::filesystem::path> ? fields::join("\"", v, "\"") : v);  // a path quoted, even empty
    if (*d.doc) out << "   # " << d.doc;
    out << "\n";
  });
  out << "trial:   # each setting by the one name that --set, StartTrial's options and a report's settings use\n"
      << "  minutes: " << c.default_minutes << "   # a trial's length when its request gives none (--minutes); not a setting\n";
  for (const explorer::SettingInfo& s : explorer::trial_settings()) {
    const std::string v = explorer::setting_value(c.trial, s.name);
    out << "  " << s.name << ": " << (v.empty() ? "\"\"" : v) << "   # " << describe(s) << "\n";
  }
  out << "robots: [";
  for (std::size_t i = 0; i < c.robots.size(); ++i) out << (i ? ", " : "") << c.robots[i];
  out << "]   # the robots this server may drive: " << robot_kind_names() << "\n"
      << "robot:   # a ros2 robot's settings (TurtleBot3's defaults); a StartTrial option robot.NAME overrides one\n";
  static const auto ros2_settings = fields::flatten<ros2::Ros2Config>();
  write_nested(out, 1, ros2_settings, [&](const std::string& name) {
    const auto* s = fields::find(ros2_settings, name);
    return s ? s->get(c.ros2_robot) : std::string();
  });
  return out.str();
}

void require_private_file(const std::filesystem::path& file, const std::string& field) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::perms perms = fs::status(file, ec).permissions();
  if (ec) throw ConfigError(field + ": cannot read '" + file.string() + "': " + ec.message());
  const fs::perms shared = fs::perms::group_all | fs::perms::others_all;
  if ((perms & shared) == fs::perms::none) return;
  char mode[8];
  std::snprintf(mode, sizeof mode, "%04o", unsigned(perms & fs::perms::mask));
  throw ConfigError(field + ": '" + file.string() + "' is open to other users (mode " + mode + "); make it private: chmod 600 '" + file.string() +
                    "'");
}

std::filesystem::path resolved_worlds_dir(const ServerConfig& c) { return c.worlds_dir.empty() ? c.data_dir / "worlds" : c.worlds_dir; }

int resolved_workers(const ServerConfig& c) {
  if (c.workers > 0) return c.workers;
  return std::max(1, int(std::thread::hardware_concurrency()));
}

}  // namespace vemx::server
