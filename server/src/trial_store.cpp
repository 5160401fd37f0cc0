#include "vemx/server/trial_store.hpp"

#include <cstdio>
#include <mutex>
#include <stdexcept>

#include "sqlite_db.hpp"

namespace vemx::server {

namespace {

using sqlite::Statement;

constexpr const char* kColumns =
    "id, state, world, condition, seed, minutes, model_id, options_json, created_utc, finished_utc, end_reason, error, sim_time_s, "
    "rooms_explored, anomaly_rooms_explored, robot, memory";

TrialRecord read_record(const Statement& s) {
  TrialRecord r;
  r.id = s.text(0);
  r.state = s.text(1);
  r.world = s.text(2);
  r.condition = s.text(3);
  r.seed = std::uint64_t(s.integer(4));
  r.minutes = s.real(5);
  r.model_id = s.text(6);
  r.options_json = s.text(7);
  r.created_utc = s.text(8);
  r.finished_utc = s.text(9);
  r.end_reason = s.text(10);
  r.error = s.text(11);
  r.sim_time_s = s.real(12);
  r.rooms_explored = int(s.integer(13));
  r.anomaly_rooms_explored = int(s.integer(14));
  r.robot = s.text(15);
  r.memory = s.text(16);
  return r;
}

}  // namespace

struct TrialStore::Impl {
  Impl(const std::filesystem::path& path, std::filesystem::path recordings_dir) : db(path, "trials.sqlite"), recordings(std::move(recordings_dir)) {}
  sqlite::Database db;
  const std::filesystem::path recordings;
  mutable std::mutex mutex;  // one connection, shared by the server's threads

  void write_mutable(const TrialRecord& r) {
    Statement s(db,
                "UPDATE trials SET state = ?2, finished_utc = ?3, end_reason = ?4, error = ?5, sim_time_s = ?6, rooms_explored = ?7, "
                "anomaly_rooms_explored = ?8, model_id = ?9 WHERE id = ?1");
    s.bind(1, r.id).bind(2, r.state).bind(3, r.finished_utc).bind(4, r.end_reason).bind(5, r.error).bind(6, r.sim_time_s);
    s.bind(7, std::int64_t(r.rooms_explored)).bind(8, std::int64_t(r.anomaly_rooms_explored)).bind(9, r.model_id);
    s.step();
    if (db.changes() != 1) throw std::runtime_error("trials.sqlite: no trial " + r.id);
  }

  TrialRecord with_recording(TrialRecord r) const {
    std::error_code ec;
    const std::uintmax_t bytes = std::filesystem::file_size(recordings / (r.id + ".mcap"), ec);
    if (!ec) r.recording_bytes = std::uint64_t(bytes);
    return r;
  }
};

TrialStore::TrialStore(const std::filesystem::path& data_dir) : impl_(std::make_unique<Impl>(data_dir / "trials.sqlite", data_dir / "recordings")) {
  impl_->db.exec(
      "CREATE TABLE IF NOT EXISTS trials ("
      " seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT UNIQUE NOT NULL, state TEXT NOT NULL, world TEXT NOT NULL,"
      " condition TEXT NOT NULL, seed INTEGER NOT NULL, minutes REAL NOT NULL, model_id TEXT NOT NULL, options_json TEXT NOT NULL,"
      " created_utc TEXT NOT NULL, finished_utc TEXT NOT NULL, end_reason TEXT NOT NULL, error TEXT NOT NULL,"
      " sim_time_s REAL NOT NULL, rooms_explored INTEGER NOT NULL, anomaly_rooms_explored INTEGER NOT NULL,"
      " report_json TEXT, map_png BLOB, robot TEXT NOT NULL DEFAULT 'sim', memory TEXT NOT NULL DEFAULT '', map_pgm BLOB, map_yaml TEXT);");
  // A data directory from before robots were named (its trials all drove the simulator) or memories were.
  bool has_robot = false, has_memory = false, has_nav2_map = false;
  for (Statement columns(impl_->db, "PRAGMA table_info(trials)"); columns.step();) {
    has_robot = has_robot || columns.text(1) == "robot";
    has_memory = has_memory || columns.text(1) == "memory";
    has_nav2_map = has_nav2_map || columns.text(1) == "map_pgm";
  }
  if (!has_robot) impl_->db.exec("ALTER TABLE trials ADD COLUMN robot TEXT NOT NULL DEFAULT 'sim'");
  if (!has_memory) impl_->db.exec("ALTER TABLE trials ADD COLUMN memory TEXT NOT NULL DEFAULT ''");
  if (!has_nav2_map) impl_->db.exec("ALTER TABLE trials ADD COLUMN map_pgm BLOB; ALTER TABLE trials ADD COLUMN map_yaml TEXT");
}

TrialStore::~TrialStore() = default;

std::string TrialStore::insert(TrialRecord r) {
  std::lock_guard lock(impl_->mutex);
  impl_->db.transaction([&] {
    Statement next(impl_->db, "SELECT COALESCE(MAX(seq), 0) + 1 FROM trials");
    next.step();
    char id[32];
    std::snprintf(id, sizeof id, "t%06lld", static_cast<long long>(next.integer(0)));
    r.id = id;
    Statement s(impl_->db,
                "INSERT INTO trials (id, state, world, condition, seed, minutes, model_id, options_json, created_utc, finished_utc,"
                " end_reason, error, sim_time_s, rooms_explored, anomaly_rooms_explored, robot, memory) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8,"
                " ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)");
    s.bind(1, r.id).bind(2, r.state).bind(3, r.world).bind(4, r.condition).bind(5, std::int64_t(r.seed)).bind(6, r.minutes);
    s.bind(7, r.model_id).bind(8, r.options_json).bind(9, r.created_utc).bind(10, r.finished_utc).bind(11, r.end_reason);
    s.bind(12, r.error).bind(13, r.sim_time_s).bind(14, std::int64_t(r.rooms_explored)).bind(15, std::int64_t(r.anomaly_rooms_explored));
    s.bind(16, r.robot).bind(17, r.memory);
    s.step();
  });
  return r.id;
}

void TrialStore::update(const TrialRecord& r) {
  std::lock_guard lock(impl_->mutex);
  impl_->write_mutable(r);
}

void TrialStore::finish(const TrialRecord& r, const StoredReport& report) {
  std::lock_guard lock(impl_->mutex);
  impl_->db.transaction([&] {
    impl_->write_mutable(r);
    Statement s(impl_->db, "UPDATE trials SET report_json = ?2, map_png = ?3, map_pgm = ?4, map_yaml = ?5 WHERE id = ?1");
    s.bind(1, r.id).bind(2, report.json).bind_blob(3, report.png);
    s.bind_blob(4, std::vector<unsigned char>(report.pgm.begin(), report.pgm.end())).bind(5, report.yaml);
    s.step();
  });
}

std::optional<TrialRecord> TrialStore::get(const std::string& id) const {
  std::lock_guard lock(impl_->mutex);
  Statement s(impl_->db, (std::string("SELECT ") + kColumns + " FROM trials WHERE id = ?1").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return impl_->with_recording(read_record(s));
}

std::vector<TrialRecord> TrialStore::list(std::size_t limit) const {
  std::lock_guard lock(impl_->mutex);
  Statement s(impl_->db, (std::string("SELECT ") + kColumns + " FROM trials ORDER BY seq DESC LIMIT ?1").c_str());
  s.bind(1, std::int64_t(limit));
  std::vector<TrialRecord> out;
  while (s.step()) out.push_back(impl_->with_recording(read_record(s)));
  return out;
}

std::optional<StoredReport> TrialStore::report(const std::string& id) const {
  std::lock_guard lock(impl_->mutex);
  Statement s(impl_->db, "SELECT report_json, map_png, map_pgm, map_yaml FROM trials WHERE id = ?1 AND report_json IS NOT NULL");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  const std::vector<unsigned char> pgm = s.blob(2);
  return StoredReport{s.text(0), s.blob(1), std::string(pgm.begin(), pgm.end()), s.text(3)};
}

std::size_t TrialStore::count_ended() const {
  std::lock_guard lock(impl_->mutex);
  Statement s(impl_->db, "SELECT COUNT(*) FROM trials WHERE state NOT IN ('queued', 'running')");
  s.step();
  return std::size_t(s.integer(0));
}

std::filesystem::path TrialStore::recording_path(const std::string& id) const { return impl_->recordings / (id + ".mcap"); }

int TrialStore::close_unfinished() {
  std::lock_guard lock(impl_->mutex);
  impl_->db.exec(
      "UPDATE trials SET state = 'interrupted', end_reason = 'interrupted', error = 'the server stopped while it ran' WHERE state = 'running';"
      "UPDATE trials SET state = 'cancelled', end_reason = 'cancelled', error = 'the server stopped before it started' WHERE state = 'queued';");
  return impl_->db.total_changes();
}

}  // namespace vemx::server
