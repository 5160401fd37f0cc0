#pragma once
// The server's named episodic memories: DATA/memories.sqlite (WAL) keeps each memory and the chain of its
// versions, every version a model of the model store (its weights, with the previous version's model as
// its parent). Learning trials attached to a memory commit their learner's weights as new versions;
// inference trials attached to it score with its newest version. A version is never rewritten: a reset
// adds a version that points at an older model. One MemoryRegistry is shared by the server's threads.
//
// Attachment rule (PROTOCOL.md §9): one learning trial per memory at a time, any number of inference
// trials. One learner keeps the lineage a chain (every version has exactly one parent, the one before it)
// and a simulated trial deterministic; two learners fed by two robots would make the weights depend on
// the order their clips happened to arrive in. A second learning trial is refused until the first ends.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "vemx/model_store/store.hpp"

namespace vemx::server {

struct MemoryVersion {
  std::string memory;
  int version = 0;                      ///< 1 (the model it was created from), 2, ...
  std::string model_id;                 ///< the model store's id of its weights
  std::string parent_model_id;          ///< the version before's model; empty for version 1
  std::string reason;                   ///< "created", "learnt" (a learning trial committed it), "reset"
  std::string trial_id;                 ///< learnt: the learning trial that committed it
  std::uint64_t steps = 0;              ///< learnt: learning steps since its parent
  std::uint64_t clips_learned = 0;      ///< clips the memory has learnt since it was created, along its chain
  std::optional<double> held_out_ssim;  ///< its mean SSIM on the held-out baseline clips (forgetting); none when unmeasured
  std::string created_utc;
};

struct MemoryInfo {
  std::string name;
  std::string architecture;
  std::string created_utc;
  MemoryVersion current;
  std::optional<std::string> learning_trial;  ///< the learning trial attached, if any
  std::vector<std::string> inference_trials;  ///< the inference trials attached, in the order they attached
};

/// What a memory's version is measured by: its model's SSIM on held-out baseline clips, the forgetting
/// measurement (the server's: the baseline world's held-out drive). Returns the mean and the threshold the
/// rule derives from it, or nothing when it cannot measure (no simulator).
struct HeldOutMeasure {
  double mean = 0.0;
  std::optional<model_store::NoveltyThreshold> threshold;
};
using MeasureHeldOut = std::function<std::optional<HeldOutMeasure>(const model_store::Manifest& manifest, const std::vector<char>& weights)>;

class MemoryRegistry {
 public:
  /// Opens (creating if needed) DATA/memories.sqlite. Throws std::runtime_error when it cannot.
  MemoryRegistry(const std::filesystem::path& data_dir, model_store::ModelStore& models, MeasureHeldOut measure);
  ~MemoryRegistry();

  /// A new memory whose version 1 is the model `from` (a tag or id). Throws InvalidArgument ("name"),
  /// AlreadyExists ("name"), NotFound ("from").
  MemoryInfo create(const std::string& name, const std::string& from);
  std::vector<MemoryInfo> list() const;
  /// Throws NotFound ("name").
  MemoryInfo get(const std::string& name) const;
  /// Oldest first. Throws NotFound ("name").
  std::vector<MemoryVersion> history(const std::string& name) const;
  /// Tags the current version's model in the model store. Throws NotFound, InvalidArgument ("tag").
  MemoryVersion snapshot(const std::string& name, const std::string& tag);
  /// A new version whose model is version `to` of this memory ("3" or "v3") or, failing that, the model `to`
  /// names, which must be of the memory's architecture and lineage (this memory's model or a descendant of
  /// one of its versions). Refused while a learning trial is attached (FailedPrecondition), NotFound ("to"),
  /// IncompatibleModel ("to").
  MemoryVersion reset(const std::string& name, const std::string& to);
  /// Forgets the memory and its history (the models stay in the model store). Refused while any trial is
  /// attached (FailedPrecondition).
  void remove(const std::string& name);

  /// The memory `name` as a trial of `condition` would attach to it, needing a memory of `architecture`.
  /// Throws InvalidArgument ("memory": a condition that takes none; "model": a model given as well),
  /// NotFound ("memory"), IncompatibleModel ("memory": of another architecture).
  MemoryInfo attachable(const std::string& name, const std::string& condition, bool model_given, const std::string& architecture) const;
  /// Attaches a trial; a learning one is refused (FailedPrecondition "memory") while another is attached.
  /// Returns the current version, whose model the trial starts with. Throws NotFound ("memory").
  MemoryVersion attach(const std::string& name, const std::string& trial_id, bool learning);
  /// The check attach() makes for a learning trial, alone: FailedPrecondition ("memory") while a learning
  /// trial is attached (for a caller that must refuse before the trial has its id).
  void require_no_learner(const std::string& name) const;
  /// The trial no longer uses the memory (it ended or was cancelled); a no-op when it was not attached.
  void detach(const std::string& name, const std::string& trial_id);
  /// The attached learning trial's learner weights as a new version: a model (its parent the current
  /// version's, its steps, its held-out SSIM and threshold) in the store, then the version, in that order,
  /// so that a crash between the two leaves the previous version current. Throws FailedPrecondition when
  /// `trial_id` is not the memory's learner, StoreError, std::runtime_error.
  MemoryVersion commit(const std::string& name, const std::string& trial_id, const std::vector<char>& weights, std::uint64_t steps);

  /// Called after each new version (learnt or reset), outside the registry's lock, with the inference trials
  /// attached at that moment. Set once, before the registry is shared.
  using VersionListener = std::function<void(const MemoryVersion& version, const std::vector<std::string>& inference_trials)>;
  void set_version_listener(VersionListener listener) { listener_ = std::move(listener); }

 private:
  struct Impl;
  struct Attached {
    std::optional<std::string> learner;
    std::vector<std::string> inference;
  };
  MemoryVersion add_version(MemoryVersion version);  ///< under the lock: numbers and stores it, moves current
  MemoryInfo info_locked(const std::string& name) const;
  void require_no_learner_locked(const std::string& name) const;
  void notify(const MemoryVersion& version);

  model_store::ModelStore& models_;
  MeasureHeldOut measure_;
  VersionListener listener_;
  std::unique_ptr<Impl> impl_;
  mutable std::mutex mutex_;  ///< the database and attached_
  std::map<std::string, Attached> attached_;
};

/// The server's MeasureHeldOut: the model's mean SSIM on the first 40 clips of the baseline world's held-out
/// drive (those vemx-train and `vemx-memory threshold` derive a checkpoint's threshold on) and the threshold
/// memory's rule gives them. The clips are made once per frame size.
std::optional<HeldOutMeasure> measure_on_held_out_drive(const model_store::Manifest& manifest, const std::vector<char>& weights);

/// Memory names: 1-64 characters of a-z, 0-9, '-', '_' and '.'.
bool valid_memory_name(const std::string& name);

}  // namespace vemx::server
