// The server's named memories (PROTOCOL.md §5.7) through the request handler, with real trials: the lineage
// of versions two learning trials leave, a restart, reset and snapshot bit for bit, the attachment rule with
// several connections, an inference trial adopting a learning trial's new version, and every refusal with
// its code, the field it names and nothing stored changed. Each expectation quotes the manual's sentence.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "../support/handler_harness.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/server/request_handler.hpp"

using namespace vemx;
using namespace std::chrono_literals;
using test_support::Harness;
using test_support::Peer;
using test_support::request;

namespace {

wire::Envelope create(const std::string& name, const std::string& from) {
  return request(80, [&](wire::Envelope& e) {
    e.mutable_create_memory()->set_name(name);
    e.mutable_create_memory()->set_from(from);
  });
}
wire::Envelope history(const std::string& name) {
  return request(84, [&](wire::Envelope& e) { e.mutable_get_memory_history()->set_name(name); });
}
wire::Envelope list() {
  return request(82, [](wire::Envelope& e) { e.mutable_list_memories(); });
}
wire::Envelope snapshot(const std::string& name, const std::string& tag) {
  return request(86, [&](wire::Envelope& e) {
    e.mutable_snapshot_memory()->set_name(name);
    e.mutable_snapshot_memory()->set_tag(tag);
  });
}
wire::Envelope reset(const std::string& name, const std::string& to) {
  return request(88, [&](wire::Envelope& e) {
    e.mutable_reset_memory()->set_name(name);
    e.mutable_reset_memory()->set_to(to);
  });
}
wire::Envelope delete_memory(const std::string& name) {
  return request(90, [&](wire::Envelope& e) { e.mutable_delete_memory()->set_name(name); });
}
/// A trial on a memory: 0.5 minutes of robot time (300 ticks, about 25 learning steps with the defaults).
wire::Envelope start_on(const std::string& memory, const std::string& condition, std::uint64_t seed, double minutes = 0.5,
                        std::map<std::string, std::string> options = {}) {
  return request(30, [&](wire::Envelope& e) {
    auto* s = e.mutable_start_trial();
    s->set_world("eight_rooms");
    s->set_condition(condition);
    s->set_seed(seed);
    s->set_minutes(minutes);
    s->set_memory(memory);
    for (const auto& [k, v] : options) (*s->mutable_options())[k] = v;
  });
}

std::string started(Peer& p, const wire::Envelope& start) {
  const wire::Envelope a = p.one(start);
  EXPECT_TRUE(a.has_trial_started()) << a.DebugString();
  return a.trial_started().trial_id();
}

/// Waits (at most two minutes) for the trial to end; returns its record.
server::TrialRecord wait_for_end(server::ServerState& s, const std::string& trial_id) {
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  for (;;) {
    const auto r = s.manager.get(trial_id);
    if (r && r->state != "queued" && r->state != "running") return *r;
    if (std::chrono::steady_clock::now() > deadline) {
      ADD_FAILURE() << trial_id << " did not end";
      return r.value_or(server::TrialRecord{});
    }
    std::this_thread::sleep_for(50ms);
  }
}

std::vector<wire::MemoryVersion> versions_of(Peer& p, const std::string& name) {
  const wire::Envelope a = p.one(history(name));
  EXPECT_TRUE(a.has_memory_history()) << a.DebugString();
  return {a.memory_history().versions().begin(), a.memory_history().versions().end()};
}

std::string error_text(Peer& p, const wire::Envelope& e) {
  const auto a = p.answers(e);
  return !a.empty() && a.back().has_error() ? wire::ErrorCode_Name(a.back().error().code()) + " " + a.back().error().message() : "answered";
}

/// The stored weights' sha256 (ModelStore::weights checks them against the id first).
std::string sha_of_weights(server::ServerState& s, const std::string& model) {
  const std::vector<char> w = s.models.weights(model);
  return model_store::sha256_hex(w.data(), w.size());
}

nlohmann::json report_of(server::ServerState& s, const std::string& trial_id) {
  const auto stored = s.trials.report(trial_id);
  EXPECT_TRUE(stored.has_value()) << trial_id;
  return stored ? nlohmann::json::parse(stored->json) : nlohmann::json();
}

}  // namespace

TEST(Memories, TwoLearningTrialsLeaveAChainOfVersionsThatARestartKeeps) {
  const auto tweak = [](server::ServerConfig& c, const std::filesystem::path&) { c.workers = 2; };
  auto h = std::make_unique<Harness>("memory-chain", tweak, /*keep_dir=*/true);
  std::string baseline;
  std::vector<wire::MemoryVersion> before;
  {
    Peer p(h->handler());
    p.hello();
    baseline = h->state().models.manifest("baseline-convlstm").id;
    // "CreateMemory{name, from}: version 1 is the model from (tag or id)"
    const wire::Envelope made = p.one(create("lab", "baseline-convlstm"));
    ASSERT_TRUE(made.has_memory_created()) << made.DebugString();
    const wire::MemoryVersion& v1 = made.memory_created().memory().current();
    EXPECT_EQ(v1.version(), 1u);
    EXPECT_EQ(v1.model_id(), baseline);
    EXPECT_EQ(v1.reason(), "created");
    EXPECT_EQ(v1.parent_model_id(), "");
    // "held_out_ssim (the model's mean SSIM on the first 40 clips of the baseline world's held-out drive ...: the
    // clips a checkpoint's threshold is derived on)": the shipped manifest's held-out mean, measured again
    ASSERT_TRUE(v1.has_held_out_ssim());
    EXPECT_NEAR(v1.held_out_ssim(), h->state().models.manifest(baseline).novelty_threshold->held_out_mean, 1e-6);

    // "Its learner's weights become a new version every memory.commit_every_steps learning steps ... and at its end"
    const std::string first = started(p, start_on("lab", "lstm-learning", 3, 0.5, {{"memory.commit_every_steps", "10"}}));
    EXPECT_EQ(h->state().manager.get(first)->model_id, baseline) << "an lstm-learning trial starts from the memory's current version";
    EXPECT_EQ(wait_for_end(h->state(), first).state, "finished");
    std::vector<wire::MemoryVersion> after_first = versions_of(p, "lab");
    ASSERT_GE(after_first.size(), 3u) << "at least one commit during the trial and one at its end";
    std::uint64_t steps = 0;
    for (std::size_t i = 1; i < after_first.size(); ++i) {
      const wire::MemoryVersion& v = after_first[i];
      EXPECT_EQ(v.version(), i + 1);
      EXPECT_EQ(v.reason(), "learnt");
      EXPECT_EQ(v.trial_id(), first);
      EXPECT_EQ(v.parent_model_id(), after_first[i - 1].model_id()) << "each version's parent is the version before's model";
      EXPECT_EQ(h->state().models.manifest(v.model_id()).parent, v.parent_model_id()) << "the model's manifest names it too";
      if (i + 1 < after_first.size()) {
        EXPECT_EQ(v.steps(), 10u) << "every 10 steps";
      }
      steps += v.steps();
      EXPECT_EQ(v.clips_learned(), steps) << "clips learnt since the memory was created, along its chain";
      EXPECT_TRUE(v.has_held_out_ssim());
      EXPECT_EQ(h->state().models.manifest(v.model_id()).steps, h->state().models.manifest(baseline).steps + std::int64_t(steps));
    }
    const wire::MemoryVersion last_of_first = after_first.back();
    EXPECT_NE(last_of_first.model_id(), baseline) << "learning changed the weights";

    // "The next learning trial starts from exactly the last version's weights (same sha256)."
    const std::string second = started(p, start_on("lab", "lstm-learning", 4, 0.5, {{"memory.commit_every_steps", "1000"}}));
    EXPECT_EQ(h->state().manager.get(second)->model_id, last_of_first.model_id());
    EXPECT_EQ(sha_of_weights(h->state(), h->state().manager.get(second)->model_id), last_of_first.model_id());
    EXPECT_EQ(wait_for_end(h->state(), second).state, "finished");
    EXPECT_EQ(report_of(h->state(), second)["summary"]["model_id"], last_of_first.model_id());
    before = versions_of(p, "lab");
    ASSERT_EQ(before.size(), after_first.size() + 1) << "one version at the second trial's end";
    EXPECT_EQ(before.back().trial_id(), second);
    EXPECT_EQ(before.back().parent_model_id(), last_of_first.model_id());
    // ListTrials shows each trial's memory
    EXPECT_EQ(h->state().manager.get(second)->memory, "lab");
  }
  // "a restart keeps every memory and its history" (the first server gone first: it holds the data directory)
  h.reset();
  h = std::make_unique<Harness>("memory-chain", tweak, /*keep_dir=*/false, /*reuse=*/true);
  Peer p(h->handler());
  p.hello();
  const std::vector<wire::MemoryVersion> after = versions_of(p, "lab");
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) EXPECT_EQ(after[i].SerializeAsString(), before[i].SerializeAsString()) << "version " << i + 1;
  const wire::Envelope listed = p.one(list());
  ASSERT_EQ(listed.memory_list().memories_size(), 1);
  EXPECT_EQ(listed.memory_list().memories(0).current().SerializeAsString(), before.back().SerializeAsString());
  EXPECT_EQ(listed.memory_list().memories(0).learning_trial(), "") << "nothing is attached after a restart";
}

TEST(Memories, ResetRestoresAVersionBitForBitAndSnapshotTagsIt) {
  Harness h("memory-reset");
  Peer p(h.handler());
  p.hello();
  ASSERT_TRUE(p.one(create("lab", "baseline-convlstm")).has_memory_created());
  const std::string trial = started(p, start_on("lab", "lstm-learning", 5, 0.3));
  wait_for_end(h.state(), trial);
  const std::vector<wire::MemoryVersion> learnt = versions_of(p, "lab");
  ASSERT_EQ(learnt.size(), 2u);
  const std::vector<char> v1_weights = h.state().models.weights(learnt[0].model_id());

  // "ResetMemory{name, to}: a new version whose model is version to (3 or v3)"
  const wire::Envelope r = p.one(reset("lab", "v1"));
  ASSERT_TRUE(r.has_memory_reset()) << r.DebugString();
  EXPECT_EQ(r.memory_reset().version().version(), 3u) << "a version is never rewritten: the reset adds one";
  EXPECT_EQ(r.memory_reset().version().reason(), "reset");
  EXPECT_EQ(r.memory_reset().version().model_id(), learnt[0].model_id());
  EXPECT_EQ(r.memory_reset().version().parent_model_id(), learnt[1].model_id());
  EXPECT_EQ(r.memory_reset().version().clips_learned(), 0u) << "a reset takes its target's clips";
  EXPECT_EQ(r.memory_reset().version().held_out_ssim(), learnt[0].held_out_ssim());
  const std::string current = p.one(list()).memory_list().memories(0).current().model_id();
  EXPECT_EQ(h.state().models.weights(current), v1_weights) << "bit for bit";
  // the next learning trial starts from it
  const std::string next = started(p, start_on("lab", "lstm-learning", 6, 0.05));
  EXPECT_EQ(h.state().manager.get(next)->model_id, learnt[0].model_id());
  wait_for_end(h.state(), next);

  // "by the model to names ... of its lineage": the first trial's model, by id
  const wire::Envelope back = p.one(reset("lab", learnt[1].model_id()));
  ASSERT_TRUE(back.has_memory_reset()) << back.DebugString();
  EXPECT_EQ(back.memory_reset().version().clips_learned(), learnt[1].clips_learned());

  // "SnapshotMemory{name, tag}: tags the current version's model in the model store"
  const wire::Envelope s = p.one(snapshot("lab", "lab-day1"));
  ASSERT_TRUE(s.has_memory_snapshotted()) << s.DebugString();
  EXPECT_EQ(s.memory_snapshotted().tag(), "lab-day1");
  EXPECT_EQ(h.state().models.resolve("lab-day1"), learnt[1].model_id());
  EXPECT_EQ(versions_of(p, "lab").size(), learnt.size() + 3) << "a snapshot adds no version";
}

TEST(Memories, OneLearnerAtATimeAndInferenceTrialsAdoptItsVersions) {
  Harness h("memory-attach", [](server::ServerConfig& c, const std::filesystem::path&) { c.workers = 3; });
  Peer a(h.handler()), b(h.handler()), c(h.handler()), watcher(h.handler());
  for (Peer* p : {&a, &b, &c, &watcher}) p->hello();
  ASSERT_TRUE(a.one(create("lab", "baseline-convlstm")).has_memory_created());
  // The watcher follows the memory: "Each new version (learnt or reset) arrives as a TrialEvent whose body is memory_version"
  const wire::Envelope sub = watcher.one(request(40, [](wire::Envelope& e) {
    e.mutable_subscribe()->add_streams(wire::MEMORY);
    e.mutable_subscribe()->set_memory("lab");
  }));
  ASSERT_TRUE(sub.has_subscribed()) << sub.DebugString();

  // An inference trial first (on b), then the learner (on a): "any number of inference trials"
  const std::string inference = started(b, start_on("lab", "lstm-inference", 7, 30.0));  // stopped once the learner has ended
  const std::string learner = started(a, start_on("lab", "lstm-learning", 8, 0.5, {{"memory.commit_every_steps", "8"}}));
  // "A second lstm-learning StartTrial on a memory is refused (FAILED_PRECONDITION, step 6c) until the first has ended"
  EXPECT_EQ(error_text(b, start_on("lab", "lstm-learning", 9)),
            "FAILED_PRECONDITION memory: learning trial " + learner +
                " is attached to memory 'lab' (one learning trial per memory at a time; start this one when it has ended)");
  EXPECT_EQ(error_text(c, start_on("lab", "lstm-learning", 9)).substr(0, 19), "FAILED_PRECONDITION") << "from any connection";
  const wire::Envelope listed = c.one(list());
  ASSERT_EQ(listed.memory_list().memories_size(), 1);
  EXPECT_EQ(listed.memory_list().memories(0).learning_trial(), learner);
  ASSERT_EQ(listed.memory_list().memories(0).inference_trials_size(), 1);
  EXPECT_EQ(listed.memory_list().memories(0).inference_trials(0), inference);
  // "Refused while a learning trial is attached", "a trial attached (queued or running)"
  EXPECT_EQ(error_text(a, reset("lab", "1")).substr(0, 19), "FAILED_PRECONDITION");
  EXPECT_EQ(error_text(a, delete_memory("lab")).substr(0, 19), "FAILED_PRECONDITION");
  // "SwapModel of a trial attached to a memory is FAILED_PRECONDITION"
  EXPECT_EQ(error_text(a, request(
                              70,
                              [&](wire::Envelope& e) {
    e.mutable_swap_model()->set_model("baseline-convlstm");
    e.mutable_swap_model()->set_trial_id(inference);
                              }))
                .substr(0, 19),
            "FAILED_PRECONDITION");

  wait_for_end(h.state(), learner);
  EXPECT_EQ(b.one(request(32, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(inference); })).trial_stopping().state(), "running");
  EXPECT_EQ(wait_for_end(h.state(), inference).state, "stopped");
  const std::vector<wire::MemoryVersion> versions = versions_of(a, "lab");
  ASSERT_GE(versions.size(), 3u);
  // "adopts each new version at its next tick as a hot swap (a ModelSwap event and an entry in its report's model_swaps)"
  const nlohmann::json report = report_of(h.state(), inference);
  std::vector<std::string> swapped;
  for (const auto& s : report["model_swaps"]) swapped.push_back(s["model_id"]);
  std::vector<std::string> learnt;
  for (std::size_t i = 1; i < versions.size(); ++i) learnt.push_back(versions[i].model_id());
  EXPECT_EQ(swapped, learnt) << "every version the learner committed while the inference trial ran, in order";
  EXPECT_EQ(report["summary"]["model_id"], versions[0].model_id()) << "it started with the current version";
  // the MEMORY stream saw the same versions, with the learning trial's id
  std::vector<std::string> streamed;
  for (const wire::Envelope& e : watcher.ask(request(1001, [](wire::Envelope& e) { e.mutable_status_request(); })))
    if (e.has_event() && e.event().has_memory_version()) {
      EXPECT_EQ(e.event().trial_id(), learner);
      EXPECT_EQ(e.request_id(), 40u) << "events carry the Subscribe's request id";
      streamed.push_back(e.event().memory_version().model_id());
    }
  EXPECT_EQ(streamed, learnt);
  // Both ended: the next learner may start
  EXPECT_TRUE(b.one(start_on("lab", "lstm-learning", 9, 0.05)).has_trial_started());
}

TEST(Memories, BadRequestsAreRefusedNamingTheFieldAndChangeNothing) {
  Harness h("memory-refusals");
  Peer p(h.handler());
  p.hello();
  ASSERT_TRUE(p.one(create("lab", "baseline-convlstm")).has_memory_created());
  ASSERT_TRUE(p.one(create("vae-lab", "baseline-vae")).has_memory_created());
  const std::string before = p.one(list()).SerializeAsString();
  const std::string lab_history = p.one(history("lab")).SerializeAsString();

  // §5.7's table, row by row
  EXPECT_EQ(error_text(p, create("lab", "baseline-convlstm")), "ALREADY_EXISTS create_memory.name: a memory 'lab' exists already");
  EXPECT_EQ(error_text(p, create("Lab", "baseline-convlstm")),
            "INVALID_ARGUMENT create_memory.name: use 1-64 characters of a-z, 0-9, '-', '_' and '.'");
  EXPECT_EQ(error_text(p, create(std::string(65, 'a'), "baseline-convlstm")).substr(0, 36), "INVALID_ARGUMENT create_memory.name:");
  EXPECT_EQ(error_text(p, create("new", "nothing")).substr(0, 29), "NOT_FOUND create_memory.from:");
  EXPECT_EQ(error_text(p, history("nowhere")), "NOT_FOUND get_memory_history.name: no memory 'nowhere'");
  EXPECT_EQ(error_text(p, snapshot("nowhere", "t")), "NOT_FOUND snapshot_memory.name: no memory 'nowhere'");
  EXPECT_EQ(error_text(p, snapshot("lab", "Bad Tag")).substr(0, 38), "INVALID_ARGUMENT snapshot_memory.tag: ");
  EXPECT_EQ(error_text(p, snapshot("lab", "baseline-vae")).substr(0, 38), "INVALID_ARGUMENT snapshot_memory.tag: ") << "a role";
  EXPECT_EQ(error_text(p, reset("nowhere", "1")), "NOT_FOUND reset_memory.name: no memory 'nowhere'");
  EXPECT_EQ(error_text(p, reset("lab", "v9")), "NOT_FOUND reset_memory.to: memory 'lab' has no version v9");
  EXPECT_EQ(error_text(p, reset("lab", "nothing")).substr(0, 26), "NOT_FOUND reset_memory.to:");
  const std::string vae = h.state().models.manifest("baseline-vae").id;
  EXPECT_EQ(error_text(p, reset("lab", "baseline-vae")),
            "INCOMPATIBLE_MODEL reset_memory.to: memory 'lab' is a convlstm memory; model " + vae.substr(0, 12) + " is a vae");
  // another lineage: a convlstm model that is none of lab's versions and learnt from none of them
  const model_store::Manifest shipped = h.state().models.manifest("baseline-convlstm");
  std::vector<char> other = h.state().models.weights(shipped.id);
  other.push_back('\0');  // other bytes: another id (the store keeps the file; only its lineage matters here)
  model_store::Manifest stranger = shipped;
  stranger.parent = "";
  const std::string stranger_id = h.state().models.put(other, stranger);
  EXPECT_EQ(error_text(p, reset("lab", stranger_id)), "INCOMPATIBLE_MODEL reset_memory.to: model " + stranger_id.substr(0, 12) +
                                                          " is not of memory 'lab''s lineage (neither one of its versions nor learnt from one)");
  EXPECT_EQ(error_text(p, delete_memory("nowhere")), "NOT_FOUND delete_memory.name: no memory 'nowhere'");
  // StartTrial's step 5a
  EXPECT_EQ(error_text(p, start_on("nowhere", "lstm-inference", 1)), "NOT_FOUND memory: no memory 'nowhere'");
  EXPECT_EQ(error_text(p, start_on("lab", "frontier", 1)),
            "INVALID_ARGUMENT memory: a memory is for the lstm-inference and lstm-learning conditions, not frontier");
  EXPECT_EQ(error_text(p, start_on("vae-lab", "lstm-inference", 1)),
            "INCOMPATIBLE_MODEL memory: memory 'vae-lab' is a vae memory; the lstm-inference condition needs a convlstm one");
  wire::Envelope with_model = start_on("lab", "lstm-inference", 1);
  with_model.mutable_start_trial()->set_model("baseline-convlstm");
  EXPECT_EQ(error_text(p, with_model), "INVALID_ARGUMENT model: a trial on a memory starts from the memory's current version; give no model");
  // "A refused request changes nothing."
  EXPECT_EQ(p.one(list()).SerializeAsString(), before);
  EXPECT_EQ(p.one(history("lab")).SerializeAsString(), lab_history);
  EXPECT_TRUE(h.state().manager.list(10).empty()) << "no trial was recorded for a refused StartTrial";
  // "DeleteMemory{name}: forgets the memory and its history; its models stay in the store"
  ASSERT_TRUE(p.one(delete_memory("lab")).has_memory_deleted());
  EXPECT_EQ(error_text(p, history("lab")), "NOT_FOUND get_memory_history.name: no memory 'lab'");
  EXPECT_NO_THROW(h.state().models.manifest(shipped.id));
  EXPECT_TRUE(p.one(create("lab", "baseline-convlstm")).has_memory_created()) << "the name is free again";
}
