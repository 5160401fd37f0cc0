#include "vemx/model_store/store.hpp"

#include <sqlite3.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

#include "vemx/common/atomic_file.hpp"
#include "vemx/common/clock.hpp"
#include "vemx/model_store/sha256.hpp"

namespace vemx::model_store {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool is_hex(const std::string& s) { return !s.empty() && s.find_first_not_of("0123456789abcdef") == std::string::npos; }

void write_atomically(const fs::path& path, const void* data, std::size_t size) {
  try {
    write_file_atomically(path, std::string_view(static_cast<const char*>(data), size));
  } catch (const std::runtime_error& e) {
    throw StorageFault(e.what());
  }
}

std::vector<char> read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw StoreError("cannot read " + path.string());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A prepared statement that finalises itself.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) throw StorageFault(std::string("index: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement& bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.c_str(), -1, SQLITE_TRANSIENT);
    return *this;
  }
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StorageFault(std::string("index: ") + sqlite3_errmsg(db_));
  }
  std::string text(int column) const {
    const auto* p = sqlite3_column_text(stmt_, column);
    return p ? reinterpret_cast<const char*>(p) : "";
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

template <typename T>
T field(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) throw StoreError(std::string("manifest: missing field '") + key + "'");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // json converts any number to an integer, and a float out of its range is undefined behaviour (the
    // manifest fuzzer's first find: "format_version": 7.7e69).
    const json& v = j.at(key);
    const bool in_range =
        v.is_number_integer() && (v.is_number_unsigned() ? v.get<std::uint64_t>() <= std::uint64_t(std::numeric_limits<T>::max())
                                                         : v.get<std::int64_t>() >= std::int64_t(std::numeric_limits<T>::min()) &&
                                                               v.get<std::int64_t>() <= std::int64_t(std::numeric_limits<T>::max()));
    if (!in_range)
      throw StoreError(std::string("manifest: field '") + key + "' must be an integer in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                       std::to_string(std::numeric_limits<T>::max()) + "]");
  }
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw StoreError(std::string("manifest: field '") + key + "' has the wrong type");
  }
}

}  // namespace

json to_json(const Manifest& m) {
  json j = {{"format_version", m.format_version},
            {"id", m.id},
            {"architecture", m.architecture},
            {"hyperparameters", m.hyperparameters},
            {"input_size", m.input_size},
            {"training_world", m.training_world},
            {"steps", m.steps},
            {"final_ssim", m.final_ssim ? json(*m.final_ssim) : json(nullptr)},
            {"parent", m.parent},
            {"created_utc", m.created_utc},
            {"command", m.command}};
  if (const auto& t = m.novelty_threshold)
    j["novelty_threshold"] = {
        {"ssim", t->ssim},  {"rule", t->rule}, {"clips", t->clips}, {"held_out_mean", t->held_out_mean}, {"held_out_std", t->held_out_std},
        {"score", t->score}};
  return j;
}

Manifest manifest_from_json(const json& j, const ArchitectureCheck& known) {
  Manifest m;
  m.format_version = field<int>(j, "format_version");
  if (m.format_version != kManifestFormatVersion)
    throw StoreError("manifest: format_version " + std::to_string(m.format_version) + " is not " + std::to_string(kManifestFormatVersion));
  m.id = field<std::string>(j, "id");
  m.architecture = field<std::string>(j, "architecture");
  if (m.architecture.empty() || (known && !known(m.architecture))) throw StoreError("manifest: architecture '" + m.architecture + "' is unknown");
  m.hyperparameters = field<json>(j, "hyperparameters");
  m.input_size = field<int>(j, "input_size");
  m.training_world = field<std::string>(j, "training_world");
  m.steps = field<std::int64_t>(j, "steps");
  if (!j.contains("final_ssim")) throw StoreError("manifest: missing field 'final_ssim'");
  if (!j.at("final_ssim").is_null()) m.final_ssim = field<double>(j, "final_ssim");
  m.parent = field<std::string>(j, "parent");
  m.created_utc = field<std::string>(j, "created_utc");
  m.command = field<std::string>(j, "command");
  if (j.contains("novelty_threshold")) {
    const json t = field<json>(j, "novelty_threshold");
    if (!t.is_object()) throw StoreError("manifest: field 'novelty_threshold' has the wrong type");
    try {
      m.novelty_threshold = NoveltyThreshold{field<double>(t, "ssim"), field<std::string>(t, "rule"), field<std::string>(t, "clips"),
                                             field<double>(t, "held_out_mean"), field<double>(t, "held_out_std")};
      if (t.contains("score")) {
        m.novelty_threshold->score = field<json>(t, "score");
        if (!m.novelty_threshold->score.is_object()) throw StoreError("manifest: field 'score' has the wrong type");
      }
    } catch (const StoreError& e) {
      throw StoreError(std::string(e.what()) + " (in novelty_threshold)");
    }
    if (!(m.novelty_threshold->ssim > 0.0 && m.novelty_threshold->ssim <= 1.0))
      throw StoreError("manifest: novelty_threshold.ssim " + std::to_string(m.novelty_threshold->ssim) + " is not in (0, 1]");
  }
  return m;
}

struct ModelStore::Impl {
  fs::path dir;
  ArchitectureCheck known;
  sqlite3* db = nullptr;
  /// One connection and one set of files shared by the server's threads; recursive because the public
  /// operations call resolve().
  mutable std::recursive_mutex mutex;
  fs::path object(const std::string& id, const char* ext) const { return dir / "objects" / (id + ext); }
  void exec(const char* sql) {
    char* error = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &error) != SQLITE_OK) {
      const std::string message = error ? error : "unknown error";
      sqlite3_free(error);
      throw StorageFault("index: " + message);
    }
  }
};

ModelStore::ModelStore(const fs::path& dir, ArchitectureCheck known) : impl_(std::make_unique<Impl>()) {
  impl_->dir = dir;
  impl_->known = std::move(known);
  std::error_code ec;
  fs::create_directories(dir / "objects", ec);
  if (ec) throw StorageFault("model store: cannot create '" + dir.string() + "': " + ec.message());
  // A write a crash cut short left its temporary file (objects are renamed into place whole): remove it.
  for (const auto& entry : fs::directory_iterator(dir / "objects", ec))
    if (entry.path().extension() == ".tmp") fs::remove(entry.path(), ec);
  if (sqlite3_open((dir / "index.sqlite").c_str(), &impl_->db) != SQLITE_OK) {
    const std::string message = sqlite3_errmsg(impl_->db);
    sqlite3_close(impl_->db);
    throw StorageFault("model store: cannot open its index: " + message);
  }
  sqlite3_busy_timeout(impl_->db, 5000);
  impl_->exec(
      "PRAGMA journal_mode=WAL;"
      "CREATE TABLE IF NOT EXISTS models (id TEXT PRIMARY KEY, architecture TEXT NOT NULL, created_utc TEXT NOT NULL,"
      " manifest TEXT NOT NULL);"
      "CREATE TABLE IF NOT EXISTS tags (tag TEXT PRIMARY KEY, id TEXT NOT NULL REFERENCES models(id));");
}

ModelStore::~ModelStore() { sqlite3_close(impl_->db); }
const fs::path& ModelStore::directory() const { return impl_->dir; }

std::string ModelStore::put(const std::vector<char>& weights, Manifest manifest) {
  std::lock_guard lock(impl_->mutex);
  manifest.id = sha256_hex(weights.data(), weights.size());
  manifest_from_json(to_json(manifest), impl_->known);  // validates before anything is written
  const std::string& id = manifest.id;
  if (!fs::exists(impl_->object(id, ".pt"))) write_atomically(impl_->object(id, ".pt"), weights.data(), weights.size());
  const std::string text = to_json(manifest).dump(2) + "\n";
  if (!fs::exists(impl_->object(id, ".json"))) write_atomically(impl_->object(id, ".json"), text.data(), text.size());
  Statement(impl_->db, "INSERT OR IGNORE INTO models (id, architecture, created_utc, manifest) VALUES (?, ?, ?, ?)")
      .bind(1, id)
      .bind(2, manifest.architecture)
      .bind(3, manifest.created_utc)
      .bind(4, text)
      .step();
  return id;
}

std::string ModelStore::resolve(const std::string& reference) const {
  std::lock_guard lock(impl_->mutex);
  {
    Statement tag(impl_->db, "SELECT id FROM tags WHERE tag = ?");
    tag.bind(1, reference);
    if (tag.step()) return tag.text(0);
  }
  if (is_hex(reference) && reference.size() >= 8) {
    Statement prefix(impl_->db, "SELECT id FROM models WHERE substr(id, 1, length(?1)) = ?1");
    prefix.bind(1, reference);
    std::vector<std::string> ids;
    while (prefix.step()) ids.push_back(prefix.text(0));
    if (ids.size() == 1) return ids.front();
    if (ids.size() > 1) throw StoreError("model '" + reference + "': the prefix matches " + std::to_string(ids.size()) + " models");
  }
  throw StoreError("model '" + reference + "': no such tag or id in the store");
}

Manifest ModelStore::manifest(const std::string& reference) const {
  std::lock_guard lock(impl_->mutex);
  const std::string id = resolve(reference);
  Statement row(impl_->db, "SELECT manifest FROM models WHERE id = ?");
  row.bind(1, id);
  if (!row.step()) throw StoreError("model '" + id + "': indexed nowhere");
  try {
    return manifest_from_json(json::parse(row.text(0)));
  } catch (const json::exception& e) {
    throw StoreError("model '" + id + "': its manifest is not JSON");
  }
}

std::vector<char> ModelStore::weights(const std::string& reference) const {
  std::lock_guard lock(impl_->mutex);
  const std::string id = resolve(reference);
  std::vector<char> bytes = read_file(impl_->object(id, ".pt"));
  const std::string digest = sha256_hex(bytes.data(), bytes.size());
  if (digest != id) throw StoreError("model '" + id + "': its weights file is corrupt (sha256 " + digest.substr(0, 12) + "...)");
  return bytes;
}

std::filesystem::path ModelStore::verified_weights_file(const std::string& reference) const {
  std::lock_guard lock(impl_->mutex);
  const std::string id = resolve(reference);
  const std::filesystem::path file = impl_->object(id, ".pt");
  std::string digest;
  try {
    digest = sha256_file_hex(file);
  } catch (const std::runtime_error& e) {
    throw StoreError("model '" + id + "': " + e.what());
  }
  if (digest != id) throw StoreError("model '" + id + "': its weights file is corrupt (sha256 " + digest.substr(0, 12) + "...)");
  return file;
}

void ModelStore::tag(const std::string& reference, const std::string& tag) {
  std::lock_guard lock(impl_->mutex);
  if (tag.empty() || tag.size() > 64 || tag.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-_.") != std::string::npos)
    throw StoreError("tag '" + tag + "': use 1-64 characters of a-z, 0-9, '-', '_' and '.'");
  const std::string id = resolve(reference);
  Statement(impl_->db, "INSERT INTO tags (tag, id) VALUES (?1, ?2) ON CONFLICT(tag) DO UPDATE SET id = ?2").bind(1, tag).bind(2, id).step();
}

std::vector<Manifest> ModelStore::list() const {
  std::lock_guard lock(impl_->mutex);
  std::vector<Manifest> out;
  Statement rows(impl_->db, "SELECT manifest FROM models ORDER BY created_utc, id");
  while (rows.step()) out.push_back(manifest_from_json(json::parse(rows.text(0))));
  return out;
}

std::vector<std::string> ModelStore::tags_of(const std::string& id) const {
  std::lock_guard lock(impl_->mutex);
  std::vector<std::string> out;
  Statement rows(impl_->db, "SELECT tag FROM tags WHERE id = ? ORDER BY tag");
  rows.bind(1, id);
  while (rows.step()) out.push_back(rows.text(0));
  return out;
}

CheckpointFile read_checkpoint_file(const fs::path& file, const ArchitectureCheck& known) {
  std::ifstream weights_in(file, std::ios::binary), manifest_in(file.string() + ".json");
  if (!weights_in) throw StoreError("checkpoint '" + file.string() + "': cannot be read");
  if (!manifest_in) throw StoreError("checkpoint '" + file.string() + "': its manifest " + file.string() + ".json is missing");
  CheckpointFile checkpoint{{}, {std::istreambuf_iterator<char>(weights_in), std::istreambuf_iterator<char>()}};
  try {
    checkpoint.manifest = manifest_from_json(json::parse(manifest_in), known);
  } catch (const std::exception& e) {
    throw StoreError("checkpoint '" + file.string() + "': " + e.what());
  }
  if (sha256_hex(checkpoint.weights.data(), checkpoint.weights.size()) != checkpoint.manifest.id)
    throw StoreError("checkpoint '" + file.string() + "': its sha256 does not match the manifest (corrupt or truncated)");
  return checkpoint;
}

}  // namespace vemx::model_store
