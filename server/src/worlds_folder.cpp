#include "worlds_folder.hpp"

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "vemx/common/errors.hpp"
#include "vemx/common/nearest.hpp"
#include "vemx/server/config.hpp"
#include "vemx/sim_backend/sim_robot.hpp"

namespace vemx::server {

namespace {

bool is_world_name(const std::string& name) {
  return !name.empty() && name.size() <= 64 && name.front() != '.' &&
         name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") == std::string::npos;
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "none" : out;
}

/// The line of the file's top-level `name:` value (1-based), for a refusal that points at it.
int name_line(const std::string& text) {
  try {
    const YAML::Node name = YAML::Load(text)["name"];
    return name ? name.Mark().line + 1 : 1;
  } catch (const YAML::Exception&) {
    return 1;
  }
}

}  // namespace

std::map<std::string, sim::World> load_worlds_folder(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw ConfigError("worlds_dir: '" + dir.string() + "' is not a folder (give an existing folder of world files, NAME.yaml each)");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string file_name = entry.path().filename().string();
    if (file_name.front() == '.' || !entry.is_regular_file()) continue;
    if (entry.path().extension() != ".yaml") {
      spdlog::warn("worlds_dir: {} is not read: a world file is named NAME.yaml", entry.path().string());
      continue;
    }
    files.push_back(entry.path());
  }
  if (ec) throw ConfigError("worlds_dir: cannot read '" + dir.string() + "': " + ec.message());
  std::sort(files.begin(), files.end());
  const std::vector<std::string> shipped = sim::shipped_world_names();
  std::map<std::string, sim::World> worlds;
  for (const fs::path& file : files) {
    const std::string name = file.stem().string();
    if (!is_world_name(name))
      throw ConfigError("worlds_dir: " + file.string() + ": '" + name +
                        "' is not a world name (the file's name, NAME.yaml, is the world's: 1-64 letters, digits, '_', '-', '.'); rename the file");
    if (std::find(shipped.begin(), shipped.end(), name) != shipped.end())
      throw ConfigError("worlds_dir: " + file.string() + ": '" + name + "' is a shipped world's name (shipped: " + joined(shipped) +
                        "); rename the file");
    std::ifstream in(file, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    if (!in) throw ConfigError("worlds_dir: " + file.string() + ": cannot be read");
    try {
      sim::World world = sim::parse_world(text.str(), file.string());
      if (world.name != name)
        throw sim::WorldError(file.string(), name_line(text.str()),
                              "name: '" + world.name + "' is not the file's name '" + name +
                                  "' (a world of the worlds folder is named by its file: make them the same)");
      worlds.emplace(name, std::move(world));
    } catch (const sim::WorldError& e) {
      throw ConfigError(std::string("worlds_dir: ") + e.what());
    }
  }
  return worlds;
}

WorldsFolderHost::WorldsFolderHost(const std::filesystem::path& dir, bool create_if_missing) : dir_(dir) {
  if (create_if_missing) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw std::runtime_error("worlds_dir: cannot create '" + dir.string() + "': " + ec.message());
  }
  worlds_ = load_worlds_folder(dir);
  info_ = shipped_.info();
  std::vector<std::string> own;
  for (const auto& [name, world] : worlds_) {
    info_.worlds.push_back(name);
    own.push_back(name);
  }
  spdlog::info("worlds folder {}: {}", dir.string(), own.empty() ? "no world files" : joined(own));
}

void WorldsFolderHost::check_world(const std::string& world) const {
  if (worlds_.count(world)) return;
  const auto& names = shipped_.info().worlds;
  if (std::find(names.begin(), names.end(), world) != names.end()) return;
  std::vector<std::string> own;
  for (const auto& [name, w] : worlds_) own.push_back(name);
  const bool looks_like_a_file = world.find('/') != std::string::npos || std::filesystem::path(world).extension() == ".yaml";
  std::vector<std::string> all = names;
  all.insert(all.end(), own.begin(), own.end());
  const std::vector<std::string> near = looks_like_a_file ? std::vector<std::string>() : nearest_names(world, all, 1);
  std::string message = "no world '" + world + "'" + (near.empty() ? "" : "; did you mean " + near[0] + "?") + " (shipped: " + joined(names) +
                        "; in the server's worlds folder: " + joined(own) + ")";
  if (looks_like_a_file) {
    message +=
        ". The server does not read a client's files: put the world file in the server's worlds folder (worlds_dir; DATA/worlds by default) as "
        "NAME.yaml, restart the server, and give its NAME";
    const std::string stem = std::filesystem::path(world).stem().string();
    if (worlds_.count(stem)) message += " (the folder has a world '" + stem + "': if it is this file, give that name)";
  }
  throw NotFound("world", message);
}

explorer::HostedTrial WorldsFolderHost::open(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) {
  const auto it = worlds_.find(config.world);
  if (it == worlds_.end()) return shipped_.open(config, model);  // a shipped world (or NotFound)
  sim::World world = it->second;                                 // the trial's own copy: a SimRobot moves its actors
  explorer::HostedTrial hosted;
  hosted.world = world.name;
  hosted.rooms = sim_host::rooms_of(world);
  hosted.rooms_source = "world " + world.name;
  hosted.baseline = sim_host::baseline_clips(config, model);
  hosted.robot = std::make_unique<sim::SimRobot>(std::move(world), sim_host::sim_config(config, model));
  return hosted;
}

}  // namespace vemx::server
