#pragma once
// Checkpoints, content-addressed: DIR/objects/<sha256>.pt holds the weights (a PyTorch-readable archive,
// torch.load gives a dict of name -> tensor) and DIR/objects/<sha256>.json its manifest; DIR/index.sqlite
// (WAL) indexes them and their tags. Reads verify the digest, so a corrupt or truncated file is refused.
// One ModelStore may be shared by threads.

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace vemx::model_store {

constexpr int kManifestFormatVersion = 1;

/// The curiosity threshold derived from the model's own SSIM on held-out clips (memory/novelty_threshold.hpp):
/// below it a view is novel to this model.
struct NoveltyThreshold {
  double ssim = 0.0;
  std::string rule;   ///< how it was derived: "mean - 2.5 std of 40 held-out clips"
  std::string clips;  ///< where the held-out clips came from: "eight_rooms_empty drive seed 1000"
  double held_out_mean = 0.0, held_out_std = 0.0;
  /// The novelty score it was derived under (memory::to_json of a NoveltyScoreConfig; the store keeps it as
  /// given): a threshold is used only with the score it was derived under. Manifests made before scores were
  /// had the reconstruction score.
  nlohmann::json score = {{"kind", "reconstruction"}, {"feed_order", "oldest_first"}};
};

struct Manifest {
  int format_version = kManifestFormatVersion;
  std::string id;                  ///< sha256 of the weights file
  std::string architecture;        ///< an architecture the store's ArchitectureCheck knows ("convlstm", "vae")
  nlohmann::json hyperparameters;  ///< the model configuration's fields
  int input_size = 0;              ///< square input, pixels
  std::string training_world;
  std::int64_t steps = 0;
  std::optional<double> final_ssim;
  std::optional<NoveltyThreshold> novelty_threshold;  ///< absent in checkpoints made before thresholds were
  std::string parent;                                 ///< the checkpoint training started from, or empty
  std::string created_utc;                            ///< ISO 8601
  std::string command;                                ///< the command line that made it
};

/// Which architectures a manifest may name. The store knows none itself: the models are memory's, which the
/// store does not link (it would bring LibTorch), so its owner passes memory's registry
/// (memory::is_architecture). Empty: any architecture but the empty name.
using ArchitectureCheck = std::function<bool(const std::string& architecture)>;

nlohmann::json to_json(const Manifest& m);
/// The manifest's novelty threshold's SSIM, if it has one.
inline std::optional<double> novelty_threshold_of(const Manifest& m) {
  return m.novelty_threshold ? std::optional<double>(m.novelty_threshold->ssim) : std::nullopt;
}
/// The score the manifest's novelty threshold was derived under; null without a threshold.
inline nlohmann::json novelty_threshold_score_of(const Manifest& m) { return m.novelty_threshold ? m.novelty_threshold->score : nlohmann::json(); }
/// Throws StoreError naming the field that is missing or wrong ("manifest: architecture 'x' is unknown" when
/// `known` does not know it).
Manifest manifest_from_json(const nlohmann::json& j, const ArchitectureCheck& known = {});

/// A refused operation: unknown reference, corrupt file, bad manifest. The store is left as it was.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The store's own files or index could not be read or written (a full disk, a read-only file system): not the
/// caller's mistake, so it is not a StoreError. The store is left as it was (files are written whole or not at all).
class StorageFault : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ModelStore {
 public:
  /// Opens (creating if needed) the store in `dir`; put() refuses manifests of architectures `known` does not know.
  explicit ModelStore(const std::filesystem::path& dir, ArchitectureCheck known = {});
  ~ModelStore();

  /// Stores weights with their manifest (its id is set here) and returns the id. Storing the same weights
  /// again is a no-op that returns the same id.
  std::string put(const std::vector<char>& weights, Manifest manifest);
  /// A tag, a full id or a unique prefix of at least 8 hex digits -> the id. Throws StoreError.
  std::string resolve(const std::string& reference) const;
  Manifest manifest(const std::string& reference) const;
  /// The weights, after checking that their sha256 is the id. Throws StoreError when it is not.
  std::vector<char> weights(const std::string& reference) const;
  /// The weights' file in the store, after checking (read in pieces) that its sha256 is the id: for a
  /// reader that streams it rather than holding it. Throws StoreError as weights() does.
  std::filesystem::path verified_weights_file(const std::string& reference) const;
  /// Points `tag` at the model (moving it if it pointed elsewhere).
  void tag(const std::string& reference, const std::string& tag);
  std::vector<Manifest> list() const;
  /// Tags of one model, sorted.
  std::vector<std::string> tags_of(const std::string& id) const;
  const std::filesystem::path& directory() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A checkpoint file outside a store: FILE (the weights) and FILE.json (its manifest), as vemx-train writes them.
struct CheckpointFile {
  Manifest manifest;
  std::vector<char> weights;
};
/// Reads both files; throws StoreError naming the file when one cannot be read, the manifest is invalid (its
/// architecture unknown to `known`) or the weights do not hash to its id (corrupt or truncated).
CheckpointFile read_checkpoint_file(const std::filesystem::path& file, const ArchitectureCheck& known = {});

}  // namespace vemx::model_store
