#pragma once
// The simulator as the server's robot host: the shipped worlds, and the world files of the server's worlds
// folder (worlds_dir, by default DATA/worlds). Each NAME.yaml there is world NAME; every one is read and
// validated once, when the server starts (a file refused stops the start with FILE:LINE: reason), and trials
// on it run the world as it was read then. The server never reads a file a request names.

#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "vemx/explorer/robot_host.hpp"
#include "vemx/sim_backend/world.hpp"
#include "vemx/sim_host/sim_host.hpp"

namespace vemx::server {

/// Every NAME.yaml of `dir`, loaded and validated, by NAME. Throws ConfigError "worlds_dir: ..." for a file
/// refused (its "FILE:LINE: reason"), a NAME that is not a world name or is a shipped world's, and a `dir`
/// that is not a folder.
std::map<std::string, sim::World> load_worlds_folder(const std::filesystem::path& dir);

class WorldsFolderHost final : public explorer::RobotHost {
 public:
  /// `dir`: the worlds folder, created when missing (its default); see load_worlds_folder().
  WorldsFolderHost(const std::filesystem::path& dir, bool create_if_missing);
  const explorer::HostInfo& info() const override { return info_; }
  /// A shipped world or one of the folder's; NotFound naming both lists otherwise (and, for what looks like
  /// a path, where a world file goes).
  void check_world(const std::string& world) const override;
  void check_target(const explorer::RobotTarget& target) const override { shipped_.check_target(target); }
  explorer::HostedTrial open(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) override;

 private:
  sim_host::SimHost shipped_;
  const std::filesystem::path dir_;
  std::map<std::string, sim::World> worlds_;  ///< the folder's, read at start; never changed after
  explorer::HostInfo info_;
};

}  // namespace vemx::server
