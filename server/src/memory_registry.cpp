#include "vemx/server/memory_registry.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "sqlite_db.hpp"
#include "vemx/common/clock.hpp"
#include "vemx/common/conditions.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/server/errors.hpp"

namespace vemx::server {

namespace {

using sqlite::Statement;

/// A new version of `memory` with the weights `model_id`, after the version whose model is `parent_model_id`
/// (empty for a memory's first), made at `created_utc` for `reason`; its number is add_version()'s to give.
MemoryVersion new_version(const std::string& memory, const std::string& model_id, const std::string& parent_model_id, const char* reason,
                          std::optional<double> held_out_ssim, const std::string& created_utc) {
  MemoryVersion v;
  v.memory = memory;
  v.model_id = model_id;
  v.parent_model_id = parent_model_id;
  v.reason = reason;
  v.held_out_ssim = held_out_ssim;
  v.created_utc = created_utc;
  return v;
}

constexpr const char* kVersionColumns =
    "memory, version, model_id, parent_model_id, reason, trial_id, steps, clips_learned, held_out_ssim, created_utc";

MemoryVersion read_version(const Statement& s) {
  MemoryVersion v;
  v.memory = s.text(0);
  v.version = int(s.integer(1));
  v.model_id = s.text(2);
  v.parent_model_id = s.text(3);
  v.reason = s.text(4);
  v.trial_id = s.text(5);
  v.steps = std::uint64_t(s.integer(6));
  v.clips_learned = std::uint64_t(s.integer(7));
  if (!s.is_null(8)) v.held_out_ssim = s.real(8);
  v.created_utc = s.text(9);
  return v;
}

/// "3" or "v3" -> 3; nothing for anything else.
std::optional<int> version_number(const std::string& text) {
  const std::string digits = !text.empty() && text[0] == 'v' ? text.substr(1) : text;
  if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  return std::stoi(digits);
}

}  // namespace

bool valid_memory_name(const std::string& name) {
  return !name.empty() && name.size() <= 64 && name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-_.") == std::string::npos;
}

struct MemoryRegistry::Impl {
  explicit Impl(const std::filesystem::path& path) : db(path, "memories.sqlite") {}
  sqlite::Database db;

  std::optional<std::string> architecture_of(const std::string& name) const {
    Statement s(db, "SELECT architecture FROM memories WHERE name = ?1");
    s.bind(1, name);
    if (!s.step()) return std::nullopt;
    return s.text(0);
  }
  std::vector<MemoryVersion> versions(const std::string& name) const {
    Statement s(db, std::string("SELECT ") + kVersionColumns + " FROM versions WHERE memory = ?1 ORDER BY version");
    s.bind(1, name);
    std::vector<MemoryVersion> out;
    while (s.step()) out.push_back(read_version(s));
    return out;
  }
  /// The memory's architecture; NotFound naming `field` when there is no such memory.
  std::string existing(const std::string& name, const char* field) const {
    std::optional<std::string> architecture = architecture_of(name);
    if (!architecture) throw NotFound(field, "no memory '" + name + "'");
    return *architecture;
  }
  MemoryVersion current(const std::string& name) const {
    Statement s(db, std::string("SELECT ") + kVersionColumns + " FROM versions WHERE memory = ?1 ORDER BY version DESC LIMIT 1");
    s.bind(1, name);
    if (!s.step()) throw std::runtime_error("memories.sqlite: memory '" + name + "' has no version");
    return read_version(s);
  }
};

MemoryRegistry::MemoryRegistry(const std::filesystem::path& data_dir, model_store::ModelStore& models, MeasureHeldOut measure)
    : models_(models), measure_(std::move(measure)), impl_(std::make_unique<Impl>(data_dir / "memories.sqlite")) {
  impl_->db.exec(
      "CREATE TABLE IF NOT EXISTS memories (name TEXT PRIMARY KEY, architecture TEXT NOT NULL, created_utc TEXT NOT NULL);"
      "CREATE TABLE IF NOT EXISTS versions (memory TEXT NOT NULL REFERENCES memories(name) ON DELETE CASCADE, version INTEGER NOT NULL,"
      " model_id TEXT NOT NULL, parent_model_id TEXT NOT NULL, reason TEXT NOT NULL, trial_id TEXT NOT NULL, steps INTEGER NOT NULL,"
      " clips_learned INTEGER NOT NULL, held_out_ssim REAL, created_utc TEXT NOT NULL, PRIMARY KEY (memory, version));"
      "PRAGMA foreign_keys = ON;");
}

MemoryRegistry::~MemoryRegistry() = default;

MemoryInfo MemoryRegistry::info_locked(const std::string& name) const {
  Statement s(impl_->db, "SELECT name, architecture, created_utc FROM memories WHERE name = ?1");
  s.bind(1, name);
  if (!s.step()) throw NotFound("name", "no memory '" + name + "'");
  MemoryInfo info{s.text(0), s.text(1), s.text(2), impl_->current(name), std::nullopt, {}};
  if (const auto it = attached_.find(name); it != attached_.end()) {
    info.learning_trial = it->second.learner;
    info.inference_trials = it->second.inference;
  }
  return info;
}

MemoryInfo MemoryRegistry::create(const std::string& name, const std::string& from) {
  if (!valid_memory_name(name)) throw InvalidArgument("name", "use 1-64 characters of a-z, 0-9, '-', '_' and '.'");
  model_store::Manifest manifest;
  std::vector<char> weights;
  try {
    manifest = models_.manifest(from);
    weights = models_.weights(manifest.id);
  } catch (const model_store::StoreError& e) {
    throw NotFound("from", e.what());
  }
  {
    std::lock_guard lock(mutex_);
    if (impl_->architecture_of(name)) throw AlreadyExists("name: a memory '" + name + "' exists already");
  }
  // Measured outside the lock (a fraction of a second of inference); the name is checked again below.
  const std::optional<HeldOutMeasure> measured = measure_ ? measure_(manifest, weights) : std::nullopt;
  std::lock_guard lock(mutex_);
  if (impl_->architecture_of(name)) throw AlreadyExists("name: a memory '" + name + "' exists already");
  const std::string now = utc_now();
  impl_->db.transaction([&] {
    Statement(impl_->db, "INSERT INTO memories (name, architecture, created_utc) VALUES (?1, ?2, ?3)")
        .bind(1, name)
        .bind(2, manifest.architecture)
        .bind(3, now)
        .step();
    add_version(new_version(name, manifest.id, "", "created", measured ? std::optional<double>(measured->mean) : std::nullopt, now));
  });
  spdlog::info("memory {} created from model {}", name, manifest.id.substr(0, 12));
  return info_locked(name);
}

std::vector<MemoryInfo> MemoryRegistry::list() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> names;
  for (Statement s(impl_->db, "SELECT name FROM memories ORDER BY name"); s.step();) names.push_back(s.text(0));
  std::vector<MemoryInfo> out;
  for (const std::string& name : names) out.push_back(info_locked(name));
  return out;
}

MemoryInfo MemoryRegistry::get(const std::string& name) const {
  std::lock_guard lock(mutex_);
  return info_locked(name);
}

MemoryInfo MemoryRegistry::attachable(const std::string& name, const std::string& condition, bool model_given,
                                      const std::string& architecture) const {
  if (!find_condition(condition)->takes_memory) {
    std::string takers;
    for (const ConditionSpec& c : kConditionSpecs)
      if (c.takes_memory) takers += std::string(takers.empty() ? "" : " and ") + std::string(c.name);
    throw InvalidArgument("memory", "a memory is for the " + takers + " conditions, not " + condition);
  }
  if (model_given) throw InvalidArgument("model", "a trial on a memory starts from the memory's current version; give no model");
  MemoryInfo memory;
  try {
    memory = get(name);
  } catch (const NotFound& e) {
    throw NotFound("memory", "no memory '" + name + "'");
  }
  if (memory.architecture != architecture)
    throw IncompatibleModel("memory", "memory '" + memory.name + "' is a " + memory.architecture + " memory; the " + condition +
                                          " condition needs a " + architecture + " one");
  return memory;
}

std::vector<MemoryVersion> MemoryRegistry::history(const std::string& name) const {
  std::lock_guard lock(mutex_);
  impl_->existing(name, "name");
  return impl_->versions(name);
}

MemoryVersion MemoryRegistry::snapshot(const std::string& name, const std::string& tag) {
  std::lock_guard lock(mutex_);
  impl_->existing(name, "name");
  const MemoryVersion current = impl_->current(name);
  try {
    models_.tag(current.model_id, tag);
  } catch (const model_store::StoreError& e) {  // the tag's rule
    throw InvalidArgument("tag", e.what());
  }
  return current;
}

MemoryVersion MemoryRegistry::reset(const std::string& name, const std::string& to) {
  MemoryVersion added;
  {
    std::lock_guard lock(mutex_);
    const std::string architecture = impl_->existing(name, "name");
    if (const auto it = attached_.find(name); it != attached_.end() && it->second.learner)
      throw FailedPrecondition("name: learning trial " + *it->second.learner + " is attached to memory '" + name +
                               "'; reset it once that trial has ended");
    const std::vector<MemoryVersion> versions = impl_->versions(name);
    const MemoryVersion* target = nullptr;
    if (const std::optional<int> number = version_number(to))
      for (const MemoryVersion& v : versions)
        if (v.version == *number) target = &v;
    std::string model_id;
    std::optional<double> held_out;
    std::uint64_t clips_learned = 0;  // what the weights have learnt: the target's, not the current version's
    if (target) {
      model_id = target->model_id;
      held_out = target->held_out_ssim;
      clips_learned = target->clips_learned;
    } else {
      if (version_number(to) && to[0] == 'v') throw NotFound("to", "memory '" + name + "' has no version " + to);
      model_store::Manifest m;
      try {
        m = models_.manifest(to);
      } catch (const model_store::StoreError& e) {
        throw NotFound("to", e.what());
      }
      if (m.architecture != architecture)
        throw IncompatibleModel("to",
                                "memory '" + name + "' is a " + architecture + " memory; model " + m.id.substr(0, 12) + " is a " + m.architecture);
      // Its lineage: the model is one of the versions' or descends from one (its parents, as far as the store knows them).
      std::vector<std::string> chain;
      for (std::string id = m.id; !id.empty() && chain.size() < 10000;) {
        chain.push_back(id);
        try {
          id = models_.manifest(id).parent;
        } catch (const model_store::StoreError&) {
          break;
        }
      }
      // The nearest version on its chain: the model has learnt that version's clips and its own steps since.
      const MemoryVersion* ancestor = nullptr;
      for (auto id = chain.begin(); id != chain.end() && !ancestor; ++id)
        for (const MemoryVersion& v : versions)
          if (v.model_id == *id) ancestor = &v;
      if (!ancestor)
        throw IncompatibleModel(
            "to", "model " + m.id.substr(0, 12) + " is not of memory '" + name + "''s lineage (neither one of its versions nor learnt from one)");
      model_id = m.id;
      if (ancestor->model_id == m.id)
        held_out = ancestor->held_out_ssim;
      else if (measure_)  // a model no version has had: measured as a commit is (under the lock: a reset is rare)
        if (const std::optional<HeldOutMeasure> measured = measure_(m, models_.weights(m.id))) held_out = measured->mean;
      const std::int64_t since = m.steps - models_.manifest(ancestor->model_id).steps;
      clips_learned = ancestor->clips_learned + std::uint64_t(std::max<std::int64_t>(0, since));
    }
    const MemoryVersion current = versions.back();
    MemoryVersion v = new_version(name, model_id, current.model_id, "reset", held_out, utc_now());
    v.clips_learned = clips_learned;
    impl_->db.transaction([&] { added = add_version(std::move(v)); });
  }
  spdlog::info("memory {} reset to model {} (version {})", name, added.model_id.substr(0, 12), added.version);
  notify(added);
  return added;
}

void MemoryRegistry::remove(const std::string& name) {
  std::lock_guard lock(mutex_);
  impl_->existing(name, "name");
  if (const auto it = attached_.find(name); it != attached_.end() && (it->second.learner || !it->second.inference.empty())) {
    const std::string trial = it->second.learner ? *it->second.learner : it->second.inference.front();
    throw FailedPrecondition("name: trial " + trial + " uses memory '" + name + "'; delete it once its trials have ended");
  }
  impl_->db.transaction([&] {
    Statement(impl_->db, "DELETE FROM versions WHERE memory = ?1").bind(1, name).step();
    Statement(impl_->db, "DELETE FROM memories WHERE name = ?1").bind(1, name).step();
  });
  attached_.erase(name);
  spdlog::info("memory {} deleted", name);
}

MemoryVersion MemoryRegistry::attach(const std::string& name, const std::string& trial_id, bool learning) {
  std::lock_guard lock(mutex_);
  impl_->existing(name, "memory");
  if (learning) require_no_learner_locked(name);
  Attached& a = attached_[name];
  if (learning) {
    a.learner = trial_id;
  } else {
    a.inference.push_back(trial_id);
  }
  return impl_->current(name);
}

void MemoryRegistry::require_no_learner(const std::string& name) const {
  std::lock_guard lock(mutex_);
  require_no_learner_locked(name);
}

void MemoryRegistry::require_no_learner_locked(const std::string& name) const {
  if (const auto it = attached_.find(name); it != attached_.end() && it->second.learner)
    throw FailedPrecondition("memory: learning trial " + *it->second.learner + " is attached to memory '" + name +
                             "' (one learning trial per memory at a time; start this one when it has ended)");
}

void MemoryRegistry::detach(const std::string& name, const std::string& trial_id) {
  std::lock_guard lock(mutex_);
  const auto it = attached_.find(name);
  if (it == attached_.end()) return;
  if (it->second.learner == trial_id) it->second.learner.reset();
  auto& inference = it->second.inference;
  inference.erase(std::remove(inference.begin(), inference.end(), trial_id), inference.end());
  if (!it->second.learner && inference.empty()) attached_.erase(it);
}

MemoryVersion MemoryRegistry::commit(const std::string& name, const std::string& trial_id, const std::vector<char>& weights, std::uint64_t steps) {
  MemoryVersion parent;
  {
    std::lock_guard lock(mutex_);
    const auto it = attached_.find(name);
    if (it == attached_.end() || it->second.learner != trial_id)
      throw FailedPrecondition("memory: trial " + trial_id + " is not memory '" + name + "''s learning trial");
    parent = impl_->current(name);  // no other version can come while its learner is attached (reset is refused)
  }
  // The model first (the store writes it whole, then indexes it), then the version: a crash in between
  // leaves a model no version names, and the previous version current.
  model_store::Manifest manifest = models_.manifest(parent.model_id);
  manifest.parent = parent.model_id;
  manifest.steps += std::int64_t(steps);
  manifest.created_utc = utc_now();
  manifest.command = "vemx-server: memory " + name + ", learning trial " + trial_id;
  const std::optional<HeldOutMeasure> measured = measure_ ? measure_(manifest, weights) : std::nullopt;
  if (measured) {
    manifest.final_ssim = measured->mean;
    if (measured->threshold) manifest.novelty_threshold = measured->threshold;
  }
  const std::string model_id = models_.put(weights, manifest);
  MemoryVersion added;
  {
    std::lock_guard lock(mutex_);
    MemoryVersion v =
        new_version(name, model_id, parent.model_id, "learnt", measured ? std::optional<double>(measured->mean) : std::nullopt, manifest.created_utc);
    v.trial_id = trial_id;
    v.steps = steps;
    v.clips_learned = parent.clips_learned + steps;
    impl_->db.transaction([&] { added = add_version(std::move(v)); });
  }
  spdlog::info("memory {} version {}: model {} from trial {} ({} steps)", name, added.version, model_id.substr(0, 12), trial_id, steps);
  notify(added);
  return added;
}

MemoryVersion MemoryRegistry::add_version(MemoryVersion v) {
  Statement next(impl_->db, "SELECT COALESCE(MAX(version), 0) + 1 FROM versions WHERE memory = ?1");
  next.bind(1, v.memory);
  next.step();
  v.version = int(next.integer(0));
  Statement s(impl_->db, std::string("INSERT INTO versions (") + kVersionColumns + ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)");
  s.bind(1, v.memory).bind(2, std::int64_t(v.version)).bind(3, v.model_id).bind(4, v.parent_model_id).bind(5, v.reason).bind(6, v.trial_id);
  s.bind(7, std::int64_t(v.steps)).bind(8, std::int64_t(v.clips_learned));
  if (v.held_out_ssim)
    s.bind(9, *v.held_out_ssim);
  else
    s.bind_null(9);
  s.bind(10, v.created_utc);
  s.step();
  return v;
}

void MemoryRegistry::notify(const MemoryVersion& version) {
  if (!listener_) return;
  std::vector<std::string> inference;
  {
    std::lock_guard lock(mutex_);
    if (const auto it = attached_.find(version.memory); it != attached_.end()) inference = it->second.inference;
  }
  listener_(version, inference);
}

}  // namespace vemx::server
