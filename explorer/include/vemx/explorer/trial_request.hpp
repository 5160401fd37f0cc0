#pragma once
// A trial as every front door asks for it (vemx-server's StartTrial, vemx-explore's command line and so
// vemx slurm-task, the benches) and its one resolution into a TrialConfig: the condition by name, the
// length, the settings (with their one coupling), the robot target, checked once. With HostedRun
// (robot_host.hpp) it is the only way a request becomes a running trial.

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/visual_memory.hpp"
#include "vemx/model_store/store.hpp"

namespace vemx::explorer {

struct TrialRequest {
  std::string world;
  std::string condition;  ///< a name of kConditionSpecs (vemx/common/conditions.hpp)
  std::uint64_t seed = 0;
  double minutes = 0.0;  ///< robot time; 0: TrialLimits::default_minutes
  /// Dotted trial settings in the order given ("curiosity.ssim_threshold" -> "0.9"); "robot.NAME" ones are
  /// the robot host's own (RobotTarget::options), which the host checks.
  std::vector<std::pair<std::string, std::string>> settings;
  RobotTarget robot;  ///< its kind, and for a real robot its domain, namespace and rooms
};

/// What a front door allows and how it names things in its refusals.
struct TrialLimits {
  double default_minutes = 12.0;     ///< the paper's 12
  double max_minutes = 24.0 * 60.0;  ///< vemx-server's max_minutes
  /// What a refused setting's field is called: "options." (StartTrial's options map) makes
  /// "options.tick_hz"; "" for a command line's --set.
  std::string settings_field = "options.";
};

/// The request's robot time in minutes: its own, or the default for 0 (not yet checked).
inline double requested_minutes(const TrialRequest& request, const TrialLimits& limits) {
  return request.minutes == 0.0 ? limits.default_minutes : request.minutes;
}

/// The front door's own checks between the settings and their ranges (PROTOCOL.md §5.2 steps 4b-5): the
/// robot host's target, the model. It may complete the config (a rooms file's rooms).
using FrontDoorChecks = std::function<void(TrialConfig&)>;

/// `defaults` with the request's world, condition, seed, length, settings and robot target applied, then
/// checked. A curiosity.ssim_threshold given without memory.checkpoint_threshold overrides the checkpoint's
/// own threshold (PROTOCOL.md §5.2); both given, each is as given. Throws vemx::InvalidArgument naming the
/// field, in the order of PROTOCOL.md §5.2: "condition" (unknown), "minutes" (not in (0, max_minutes]), the
/// setting (settings_field + NAME: unknown or not of its type), then whatever `checks` throws, then the
/// setting out of range (validate()) and "minutes" (shorter than one tick).
TrialConfig resolve_trial(const TrialConfig& defaults, const TrialRequest& request, const TrialLimits& limits = {},
                          const FrontDoorChecks& checks = {});

/// The architecture a trial of `config`'s condition needs ("" for frontier). Throws vemx::InvalidArgument
/// ("model": "the frontier condition uses no model") when `model_given` for a condition without one.
std::string model_architecture(const TrialConfig& config, bool model_given);

/// Throws vemx::IncompatibleModel ("model": "the lstm-inference condition needs a convlstm model, not a
/// vae") unless `model` is of the architecture the trial's condition needs.
void check_architecture(const TrialConfig& config, const ModelCheckpoint& model);

/// A stored checkpoint (its manifest and weights, from a model store or a checkpoint file) as a trial takes it.
ModelCheckpoint checkpoint_of(const model_store::Manifest& manifest, std::vector<char> weights);

/// check_architecture(), and throws vemx::IncompatibleModel ("model") unless `model` loads into a model of
/// its architecture (memory's registry decides).
void check_model(const TrialConfig& config, const ModelCheckpoint& model);

}  // namespace vemx::explorer
