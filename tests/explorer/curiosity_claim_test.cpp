// The paper's claim, end to end on the shipped ConvLSTM with the default settings: from the same start in
// the eight-room world, the blind frontier explorer enters a plain room first, while lstm-inference enters
// an anomalous one, because the curiosity bonus (and nothing else) made that room's doorway the cheapest
// frontier. Each trial stops at its first room entry, so this takes seconds.
#include <gtest/gtest.h>

#include <limits>
#include <optional>
#include <string>

#include "../support/shipped_checkpoint.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/sim_host/sim_host.hpp"

using namespace vemx;

namespace {

/// A seed whose start pose makes frontier's first room a plain one (most seeds do: the acceptance run's
/// frontier trials entered an anomalous room first in 2 of 10).
constexpr std::uint64_t kSeed = 1;

/// The goal decisions of a trial, up to its first room entry, where it stops the trial.
struct FirstRoom : explorer::TrialObserver {
  explicit FirstRoom(explorer::Trial& t) : trial(t) {}
  struct Decision {
    double t_s = 0.0;
    planner::Frontier chosen;                ///< the frontier the goal went to
    std::optional<planner::Frontier> blind;  ///< the cheapest frontier had no bonus counted
  };
  explorer::Trial& trial;
  std::optional<explorer::RoomEvent> entered;
  std::vector<Decision> decisions;

  void on_event(const explorer::TrialEvent& e) override {
    if (const auto* goal = std::get_if<explorer::GoalEvent>(&e.body)) {
      const auto& frontiers = trial.controller().frontiers();
      Decision d{e.t_s, {}, std::nullopt};
      double best_blind = std::numeric_limits<double>::infinity();
      for (const planner::Frontier& f : frontiers) {
        if (std::hypot(f.goal.x - goal->goal.x, f.goal.y - goal->goal.y) < 1e-9) d.chosen = f;
        if (f.cost + f.curiosity_bonus < best_blind) best_blind = f.cost + f.curiosity_bonus, d.blind = f;
      }
      decisions.push_back(std::move(d));
    }
    if (const auto* r = std::get_if<explorer::RoomEvent>(&e.body); r && r->what == explorer::RoomEvent::What::entered && !entered) {
      entered = *r;
      trial.request_stop();
    }
  }
};

struct Outcome {
  std::optional<explorer::RoomEvent> room;
  std::vector<FirstRoom::Decision> decisions;
};

Outcome first_room(explorer::Condition condition) {
  explorer::TrialConfig config;  // the defaults: what a user gets
  config.world = "eight_rooms";
  config.seed = kSeed;
  config.condition = condition;
  config.duration_s = 300.0;
  std::optional<explorer::ModelCheckpoint> model;
  if (condition != explorer::Condition::frontier) {
    model = test::shipped_checkpoint("baseline-convlstm.pt");
  }
  sim_host::SimHost host;
  explorer::HostedRun run(host, config, model);
  explorer::Trial& trial = run.trial();
  FirstRoom observer(trial);
  trial.add_observer(&observer);
  trial.run();
  return {observer.entered, observer.decisions};
}

}  // namespace

TEST(CuriosityClaim, LstmInferenceEntersAnAnomalousRoomFirstWhereFrontierEntersAPlainOne) {
  const Outcome blind = first_room(explorer::Condition::frontier);
  ASSERT_TRUE(blind.room.has_value()) << "frontier entered no room in 300 s";
  EXPECT_FALSE(blind.room->anomalous) << "frontier entered " << blind.room->room_id << " (" << blind.room->kind << ")";
  for (const auto& d : blind.decisions) EXPECT_EQ(d.chosen.curiosity_bonus, 0.0) << "frontier is blind: no bonus at t=" << d.t_s;

  const Outcome curious = first_room(explorer::Condition::lstm_inference);
  ASSERT_TRUE(curious.room.has_value()) << "lstm-inference entered no room in 300 s";
  EXPECT_TRUE(curious.room->anomalous) << "lstm-inference entered " << curious.room->room_id << " (" << curious.room->kind << ")";
  EXPECT_NE(curious.room->room_id, blind.room->room_id);

  // The reason: the goal that took it into the room went to a frontier whose bonus made it the cheapest;
  // without the bonus another frontier would have been chosen.
  ASSERT_FALSE(curious.decisions.empty());
  const FirstRoom::Decision& last = curious.decisions.back();
  EXPECT_GT(last.chosen.curiosity_bonus, 0.0) << "the goal into the room at t=" << last.t_s << " had no bonus";
  bool bonus_changed_a_choice = false;
  for (const auto& d : curious.decisions)
    bonus_changed_a_choice |=
        d.chosen.curiosity_bonus > 0 && d.blind && std::hypot(d.blind->goal.x - d.chosen.goal.x, d.blind->goal.y - d.chosen.goal.y) > 0.5;
  EXPECT_TRUE(bonus_changed_a_choice) << "no goal differed from the one the cost without the bonus would have chosen";
}
