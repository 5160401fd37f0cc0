// Storage faults (PROTOCOL.md §5.3, §9): the server's SQLite databases behind a VFS that refuses writes on
// demand, as a full disk does, with real trials through the request handler. A fault is answered INTERNAL
// with its cause; a trial that ends during the outage keeps its state and its report (served meanwhile, stored
// once the store takes writes again, kept across a restart); nothing half-written is left. A running trial's
// progress is stored as it runs, so a crash does not reset it to zero.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "../support/faulty_sqlite_vfs.hpp"
#include "../support/handler_harness.hpp"
#include "vemx/server/trial_store.hpp"

using namespace vemx;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using test_support::Harness;
using test_support::Peer;
using test_support::request;

namespace {

wire::Envelope start_trial(double minutes) {
  return request(3, [&](wire::Envelope& e) {
    e.mutable_start_trial()->set_world("eight_rooms");
    e.mutable_start_trial()->set_condition("frontier");
    e.mutable_start_trial()->set_seed(4);
    e.mutable_start_trial()->set_minutes(minutes);
  });
}
wire::Envelope list_trials() {
  return request(5, [](wire::Envelope& e) { e.mutable_list_trials(); });
}
wire::Envelope get_report(const std::string& id) {
  return request(6, [&](wire::Envelope& e) { e.mutable_get_report()->set_trial_id(id); });
}
wire::Envelope status() {
  return request(7, [](wire::Envelope& e) { e.mutable_status_request(); });
}
std::string error_of(const wire::Envelope& answer) {
  return answer.has_error() ? wire::ErrorCode_Name(answer.error().code()) + " " + answer.error().message() : "no error";
}

/// Waits for the trial's End on the peer's EVENTS subscription.
wire::TrialEnd wait_for_end(Peer& p, const std::string& id) {
  for (auto deadline = std::chrono::steady_clock::now() + 120s; std::chrono::steady_clock::now() < deadline;) {
    for (const auto& e : p.ask(status()))
      if (e.has_event() && e.event().trial_id() == id && e.event().has_end()) return e.event().end();
    std::this_thread::sleep_for(5ms);
  }
  ADD_FAILURE() << "no End for " << id;
  return {};
}

}  // namespace

TEST(StorageFaults, ATrialEndingInAnOutageKeepsItsStateAndReportWhichAreStoredWhenTheStoreRecovers) {
  test_support::FaultySqliteVfs vfs;
  std::string id, report_json;
  fs::path data;
  {
    Harness h("storage-outage", {}, /*keep_dir=*/true);
    data = h.state().config.data_dir;
    Peer p(h.handler());
    p.hello();
    ASSERT_TRUE(p.one(request(2, [](wire::Envelope& e) { e.mutable_subscribe()->add_streams(wire::EVENTS); })).has_subscribed());
    ASSERT_TRUE(p.one(request(8, [](wire::Envelope& e) {
                   e.mutable_create_memory()->set_name("lab");
                   e.mutable_create_memory()->set_from("baseline-convlstm");
                 })).has_memory_created());
    id = p.one(start_trial(2.0)).trial_started().trial_id();
    ASSERT_FALSE(id.empty());
    vfs.set_failing(true);  // the disk is full from now on, the trial still running

    const wire::TrialEnd end = wait_for_end(p, id);
    EXPECT_EQ(end.state(), "finished");
    EXPECT_EQ(end.reason(), "time_limit");
    // §5.3: the trial's state is its end's everywhere, although the store has not taken it yet.
    const auto s = p.one(status()).status();
    EXPECT_EQ(s.trials_running(), 0u);
    EXPECT_EQ(s.trials_ended(), 1u);
    const auto list = p.one(list_trials()).trial_list();
    ASSERT_EQ(list.trials_size(), 1);
    EXPECT_EQ(list.trials(0).state(), "finished");
    EXPECT_EQ(list.trials(0).end_reason(), "time_limit");
    EXPECT_DOUBLE_EQ(list.trials(0).sim_time_s(), 120.0);
    // §6.3: a GetReport sent on the End succeeds.
    const auto header = p.one(get_report(id));
    ASSERT_TRUE(header.has_report_header()) << error_of(header);
    report_json = header.report_header().report_json();
    EXPECT_EQ(nlohmann::json::parse(report_json)["summary"]["end_reason"], "time_limit");
    EXPECT_DOUBLE_EQ(header.report_header().sim_time_s(), 120.0);
    EXPECT_EQ(error_of(p.one(request(9, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(id); }))),
              "FAILED_PRECONDITION trial_id: trial " + id + " has already ended (finished)");

    // §9: a request the store cannot serve is INTERNAL with the cause, and stores nothing.
    const std::string full = "database or disk is full";
    const auto refused_start = p.one(start_trial(1.0));
    EXPECT_EQ(refused_start.error().code(), wire::INTERNAL) << error_of(refused_start);
    EXPECT_NE(refused_start.error().message().find(full), std::string::npos) << error_of(refused_start);
    const auto refused_tag = p.one(request(10, [](wire::Envelope& e) {
      e.mutable_tag_model()->set_model("baseline-convlstm");
      e.mutable_tag_model()->set_tag("kept");
    }));
    EXPECT_EQ(refused_tag.error().code(), wire::INTERNAL) << error_of(refused_tag);
    EXPECT_NE(refused_tag.error().message().find(full), std::string::npos) << error_of(refused_tag);
    const auto refused_snapshot = p.one(request(11, [](wire::Envelope& e) {
      e.mutable_snapshot_memory()->set_name("lab");
      e.mutable_snapshot_memory()->set_tag("lab-kept");
    }));
    EXPECT_EQ(refused_snapshot.error().code(), wire::INTERNAL) << error_of(refused_snapshot);
    EXPECT_NE(refused_snapshot.error().message().find(full), std::string::npos) << error_of(refused_snapshot);
    EXPECT_EQ(p.one(list_trials()).trial_list().trials_size(), 1);
    const auto models = p.one(request(12, [](wire::Envelope& e) { e.mutable_list_models(); }));
    for (const auto& m : models.model_list().models())
      for (const auto& tag : m.tags()) EXPECT_TRUE(tag != "kept" && tag != "lab-kept") << tag;
    EXPECT_GT(vfs.refused(), 0);

    // The store takes writes again: the kept end is stored within a few seconds (retried every 2 s).
    vfs.set_failing(false);
    server::TrialStore probe(data);
    bool stored = false;
    for (auto deadline = std::chrono::steady_clock::now() + 20s; !stored && std::chrono::steady_clock::now() < deadline;) {
      const auto r = probe.get(id);
      stored = r && r->state == "finished";
      if (!stored) std::this_thread::sleep_for(20ms);
    }
    ASSERT_TRUE(stored) << "the kept end was not stored after the outage";
    const auto stored_report = probe.report(id);
    ASSERT_TRUE(stored_report);
    EXPECT_EQ(stored_report->json, report_json);
    EXPECT_FALSE(stored_report->png.empty());
    EXPECT_DOUBLE_EQ(probe.get(id)->sim_time_s, 120.0);
  }
  // A restart reads what was stored: the trial finished, not interrupted, with the same report.
  Harness again("storage-outage", {}, /*keep_dir=*/false, /*reuse=*/true);
  Peer p(again.handler());
  p.hello();
  const auto list = p.one(list_trials()).trial_list();
  ASSERT_EQ(list.trials_size(), 1);
  EXPECT_EQ(list.trials(0).state(), "finished");
  EXPECT_EQ(p.one(get_report(id)).report_header().report_json(), report_json);
}

TEST(StorageFaults, ARunningTrialsProgressIsStoredAsItRunsSoACrashDoesNotResetIt) {
  Harness h("storage-progress");
  Peer p(h.handler());
  p.hello();
  const std::string id = p.one(start_trial(30.0)).trial_started().trial_id();
  ASSERT_FALSE(id.empty());
  // §5.3: "the stored progress of a running trial is at most 2 s old". Read from the store itself (a second
  // connection to trials.sqlite), not from the server's live view.
  server::TrialStore probe(h.state().config.data_dir);
  double stored_s = 0.0;
  for (auto deadline = std::chrono::steady_clock::now() + 30s; stored_s == 0.0 && std::chrono::steady_clock::now() < deadline;) {
    const auto r = probe.get(id);
    if (r && r->state == "running") stored_s = r->sim_time_s;
    if (stored_s == 0.0) std::this_thread::sleep_for(20ms);
  }
  EXPECT_GT(stored_s, 0.0) << "no progress stored while it ran";
  EXPECT_LT(stored_s, 30.0 * 60.0);
  EXPECT_TRUE(p.one(request(9, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(id); })).has_trial_stopping());
}
