#include "vemx/server/trial_ends.hpp"

#include <spdlog/spdlog.h>

#include <vector>

namespace vemx::server {

TrialEnds::TrialEnds(TrialStore& store) : store_(store), retrier_([this] { retry(); }) {}

TrialEnds::~TrialEnds() { stop(); }

void TrialEnds::write(const End& end) {
  if (end.report)
    store_.finish(end.record, *end.report);  // the report with its final record, in one transaction
  else
    store_.update(end.record);
}

void TrialEnds::store(const TrialRecord& record, std::optional<StoredReport> report) {
  End end{record, std::move(report)};
  try {
    write(end);
    return;
  } catch (const std::exception& e) {
    spdlog::error("trial {} {}: the store cannot take its end ({}); it is kept in memory and stored when the store takes writes again", record.id,
                  record.state, e.what());
  } catch (...) {
    spdlog::error("trial {} {}: the store cannot take its end; it is kept in memory", record.id, record.state);
  }
  try {
    std::lock_guard lock(mutex_);
    kept_.insert_or_assign(record.id, std::move(end));
    wake_.notify_one();
  } catch (const std::exception& e) {  // out of memory
    spdlog::error("trial {}: its end is lost: {}", record.id, e.what());
  }
}

std::optional<TrialRecord> TrialEnds::kept_record(const std::string& trial_id) const {
  std::lock_guard lock(mutex_);
  const auto it = kept_.find(trial_id);
  if (it == kept_.end()) return std::nullopt;
  return it->second.record;
}

std::optional<TrialEnds::End> TrialEnds::kept(const std::string& trial_id) const {
  std::lock_guard lock(mutex_);
  const auto it = kept_.find(trial_id);
  if (it == kept_.end()) return std::nullopt;
  return it->second;
}

std::size_t TrialEnds::kept_count() const {
  std::lock_guard lock(mutex_);
  return kept_.size();
}

std::size_t TrialEnds::store_kept() {
  std::map<std::string, End> pending;
  {
    std::lock_guard lock(mutex_);
    pending = kept_;  // copied: they are served from here while the store is written
  }
  std::vector<std::string> stored;
  for (const auto& [id, end] : pending) {
    try {
      write(end);
      stored.push_back(id);
      spdlog::info("trial {}: its end is stored now", id);
    } catch (const std::exception&) {
      break;  // still failing: the next round tries again (its error was logged when the end was kept)
    }
  }
  std::lock_guard lock(mutex_);
  for (const std::string& id : stored) kept_.erase(id);
  return kept_.size();
}

void TrialEnds::retry() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stopping_ || !kept_.empty(); });
    if (wake_.wait_for(lock, kStoreRetryPeriod, [&] { return stopping_; })) return;
    lock.unlock();
    store_kept();
    lock.lock();
  }
}

void TrialEnds::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (!retrier_.joinable()) return;
  retrier_.join();
  if (store_kept() > 0) {  // a last try; what the store still refuses is gone with the process
    std::lock_guard lock(mutex_);
    for (const auto& [id, end] : kept_)
      spdlog::error("trial {} {}: its end{} could not be stored before the server stopped; the next start marks it interrupted", id, end.record.state,
                    end.report ? " and report" : "");
  }
}

}  // namespace vemx::server
