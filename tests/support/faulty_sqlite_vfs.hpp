#pragma once
// A storage fault on demand for SQLite: a VFS that forwards everything to the default one (the real files,
// the real WAL) and, while failing() is set, refuses every write, truncation and sync the way a full disk
// does (SQLITE_FULL: "database or disk is full"). Registered as the process's default VFS, so every database
// the server opens afterwards goes through it; the files written before and after an outage are SQLite's own.
#include <sqlite3.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace vemx::test_support {

class FaultySqliteVfs {
 public:
  /// Becomes the default VFS until destroyed. Databases must be opened after this and closed before.
  FaultySqliteVfs() {
    real_ = sqlite3_vfs_find(nullptr);
    if (!real_) throw std::runtime_error("sqlite: no default VFS");
    instance() = this;
    vfs_ = *real_;
    vfs_.zName = "vemx-faulty";
    vfs_.szOsFile = int(sizeof(File)) + real_->szOsFile;
    vfs_.pAppData = this;
    vfs_.xOpen = &open;
    if (sqlite3_vfs_register(&vfs_, 1) != SQLITE_OK) throw std::runtime_error("sqlite: cannot register the faulty VFS");
  }
  ~FaultySqliteVfs() {
    sqlite3_vfs_unregister(&vfs_);
    instance() = nullptr;
  }
  FaultySqliteVfs(const FaultySqliteVfs&) = delete;
  FaultySqliteVfs& operator=(const FaultySqliteVfs&) = delete;

  /// From now on, writes fail (true) or go through again (false).
  void set_failing(bool failing) { failing_ = failing; }
  bool failing() const { return failing_; }
  /// Writes, truncations and syncs refused so far.
  int refused() const { return refused_; }

 private:
  struct File {
    sqlite3_file base;   // must come first: SQLite sees a File as a sqlite3_file
    sqlite3_file* real;  // the default VFS's file, in the same allocation, right after this struct
  };

  static FaultySqliteVfs*& instance() {
    static FaultySqliteVfs* vfs = nullptr;
    return vfs;
  }
  static sqlite3_file* real(sqlite3_file* f) { return reinterpret_cast<File*>(f)->real; }
  static bool refuse() {
    FaultySqliteVfs* self = instance();
    if (!self || !self->failing_) return false;
    ++self->refused_;
    return true;
  }

  static int open(sqlite3_vfs* vfs, const char* name, sqlite3_file* f, int flags, int* out_flags) {
    auto* self = static_cast<FaultySqliteVfs*>(vfs->pAppData);
    auto* file = reinterpret_cast<File*>(f);
    file->real = reinterpret_cast<sqlite3_file*>(file + 1);
    std::memset(file->real, 0, std::size_t(self->real_->szOsFile));
    file->base.pMethods = nullptr;
    const int rc = self->real_->xOpen(self->real_, name, file->real, flags, out_flags);
    if (rc != SQLITE_OK || !file->real->pMethods) return rc;
    std::call_once(self->methods_made_, [&] { self->make_methods(*file->real->pMethods); });
    file->base.pMethods = &self->methods_;
    return SQLITE_OK;
  }
  /// The default VFS's methods (the same for every file it opens), each forwarded, the writing ones refusable.
  void make_methods(const sqlite3_io_methods& real_methods) {
    methods_ = real_methods;
    FaultySqliteVfs* self = this;
    self->methods_.xClose = &close;
    self->methods_.xRead = &read;
    self->methods_.xWrite = &write;
    self->methods_.xTruncate = &truncate;
    self->methods_.xSync = &sync;
    self->methods_.xFileSize = &file_size;
    self->methods_.xLock = &lock;
    self->methods_.xUnlock = &unlock;
    self->methods_.xCheckReservedLock = &check_reserved_lock;
    self->methods_.xFileControl = &file_control;
    self->methods_.xSectorSize = &sector_size;
    self->methods_.xDeviceCharacteristics = &device_characteristics;
    self->methods_.xShmMap = &shm_map;
    self->methods_.xShmLock = &shm_lock;
    self->methods_.xShmBarrier = &shm_barrier;
    self->methods_.xShmUnmap = &shm_unmap;
    self->methods_.xFetch = &fetch;
    self->methods_.xUnfetch = &unfetch;
  }
  static int close(sqlite3_file* f) { return real(f)->pMethods->xClose(real(f)); }
  static int read(sqlite3_file* f, void* p, int n, sqlite3_int64 at) { return real(f)->pMethods->xRead(real(f), p, n, at); }
  static int write(sqlite3_file* f, const void* p, int n, sqlite3_int64 at) {
    return refuse() ? SQLITE_FULL : real(f)->pMethods->xWrite(real(f), p, n, at);
  }
  static int truncate(sqlite3_file* f, sqlite3_int64 size) { return refuse() ? SQLITE_FULL : real(f)->pMethods->xTruncate(real(f), size); }
  static int sync(sqlite3_file* f, int flags) { return refuse() ? SQLITE_IOERR_FSYNC : real(f)->pMethods->xSync(real(f), flags); }
  static int file_size(sqlite3_file* f, sqlite3_int64* size) { return real(f)->pMethods->xFileSize(real(f), size); }
  static int lock(sqlite3_file* f, int level) { return real(f)->pMethods->xLock(real(f), level); }
  static int unlock(sqlite3_file* f, int level) { return real(f)->pMethods->xUnlock(real(f), level); }
  static int check_reserved_lock(sqlite3_file* f, int* out) { return real(f)->pMethods->xCheckReservedLock(real(f), out); }
  static int file_control(sqlite3_file* f, int op, void* arg) { return real(f)->pMethods->xFileControl(real(f), op, arg); }
  static int sector_size(sqlite3_file* f) { return real(f)->pMethods->xSectorSize(real(f)); }
  static int device_characteristics(sqlite3_file* f) { return real(f)->pMethods->xDeviceCharacteristics(real(f)); }
  static int shm_map(sqlite3_file* f, int region, int size, int extend, void volatile** p) {
    return real(f)->pMethods->xShmMap(real(f), region, size, extend, p);
  }
  static int shm_lock(sqlite3_file* f, int offset, int n, int flags) { return real(f)->pMethods->xShmLock(real(f), offset, n, flags); }
  static void shm_barrier(sqlite3_file* f) { real(f)->pMethods->xShmBarrier(real(f)); }
  static int shm_unmap(sqlite3_file* f, int delete_flag) { return real(f)->pMethods->xShmUnmap(real(f), delete_flag); }
  static int fetch(sqlite3_file* f, sqlite3_int64 at, int n, void** p) { return real(f)->pMethods->xFetch(real(f), at, n, p); }
  static int unfetch(sqlite3_file* f, sqlite3_int64 at, void* p) { return real(f)->pMethods->xUnfetch(real(f), at, p); }

  sqlite3_vfs* real_ = nullptr;
  sqlite3_vfs vfs_{};
  sqlite3_io_methods methods_{};
  std::once_flag methods_made_;
  std::atomic<bool> failing_{false};
  std::atomic<int> refused_{0};
};

}  // namespace vemx::test_support
