#pragma once
// A thin layer over one SQLite connection for the server's stores (trials.sqlite, memories.sqlite): prepared
// statements and transactions, every failure a std::runtime_error naming the database.

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace vemx::server::sqlite {

class Database {
 public:
  /// Opens or creates `path` in WAL mode; `name` prefixes every error ("trials.sqlite: ...").
  Database(const std::filesystem::path& path, std::string name);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  void exec(const char* sql);
  /// Runs `body` in BEGIN IMMEDIATE ... COMMIT, rolling back when it throws (the exception goes on).
  template <class Body>
  void transaction(Body&& body) {
    exec("BEGIN IMMEDIATE");
    try {
      body();
      exec("COMMIT");
    } catch (...) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);  // the first failure is the one to report
      throw;
    }
  }
  int changes() const { return sqlite3_changes(db_); }
  int total_changes() const { return sqlite3_total_changes(db_); }
  [[noreturn]] void fail() const { throw std::runtime_error(name_ + ": " + sqlite3_errmsg(db_)); }
  sqlite3* handle() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
  std::string name_;
};

class Statement {
 public:
  Statement(const Database& db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db.handle(), sql, -1, &stmt_, nullptr) != SQLITE_OK) db.fail();
  }
  Statement(const Database& db, const std::string& sql) : Statement(db, sql.c_str()) {}
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, const std::string& v) { return check(sqlite3_bind_text(stmt_, i, v.data(), int(v.size()), SQLITE_TRANSIENT)); }
  Statement& bind(int i, double v) { return check(sqlite3_bind_double(stmt_, i, v)); }
  Statement& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind_null(int i) { return check(sqlite3_bind_null(stmt_, i)); }
  Statement& bind_blob(int i, const std::vector<unsigned char>& v) {
    return check(sqlite3_bind_blob(stmt_, i, v.data(), int(v.size()), SQLITE_TRANSIENT));
  }
  /// true: a row; false: done.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    db_.fail();
  }
  std::string text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, c));
    return p ? std::string(p, std::size_t(sqlite3_column_bytes(stmt_, c))) : std::string();
  }
  double real(int c) const { return sqlite3_column_double(stmt_, c); }
  std::int64_t integer(int c) const { return sqlite3_column_int64(stmt_, c); }
  bool is_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::vector<unsigned char> blob(int c) const {
    const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(stmt_, c));
    return p ? std::vector<unsigned char>(p, p + sqlite3_column_bytes(stmt_, c)) : std::vector<unsigned char>();
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) db_.fail();
    return *this;
  }
  const Database& db_;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace vemx::server::sqlite
