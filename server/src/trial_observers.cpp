#include "trial_observers.hpp"

#include <spdlog/spdlog.h>

#include "vemx/proto/frame.hpp"

namespace vemx::server {

TrialProgress::TrialProgress(TrialStore& store, TrialRecord record, ProgressCounts& counts)
    : store_(store), record_(std::move(record)), counts_(counts), last_stored_(std::chrono::steady_clock::now()) {}

void TrialProgress::on_event(const explorer::TrialEvent& e) {
  counts_.sim_time_s.store(e.t_s, std::memory_order_relaxed);
  counts_.tick.store(e.tick, std::memory_order_relaxed);
  if (const auto* room = std::get_if<explorer::RoomEvent>(&e.body); room && room->what == explorer::RoomEvent::What::explored) {
    counts_.rooms_explored.fetch_add(1);
    if (room->anomalous) counts_.anomaly_rooms_explored.fetch_add(1);
  }
  const auto now = std::chrono::steady_clock::now();
  if (now - last_stored_ < kProgressStorePeriod) return;
  last_stored_ = now;
  counts_.copy_to(record_);
  try {
    store_.update(record_);
    if (failing_) spdlog::info("trial {}: its progress is stored again", record_.id);
    failing_ = false;
  } catch (const std::exception& ex) {
    if (!failing_) spdlog::error("trial {}: cannot store its progress (it runs on): {}", record_.id, ex.what());
    failing_ = true;
  }
}

TrialStream::TrialStream(std::string trial_id, StreamHub& hub, const explorer::Trial& trial) : id_(std::move(trial_id)), hub_(hub), trial_(trial) {}

void TrialStream::on_event(const explorer::TrialEvent& e) {
  wire::TrialEvent out;
  out.set_tick(std::uint32_t(e.tick));
  out.set_t_s(e.t_s);
  if (const auto* pose = std::get_if<explorer::PoseEvent>(&e.body)) {
    if (hub_.wants(id_, wire::POSE)) {
      auto* p = out.mutable_pose();
      p->set_x(pose->pose.x_m);
      p->set_y(pose->pose.y_m);
      p->set_yaw(pose->pose.yaw_rad);
      p->set_v(pose->twist.linear_mps);
      p->set_w(pose->twist.angular_radps);
      hub_.publish(id_, wire::POSE, out);
    }
    if (trial_.controller().grid().width > 0 && hub_.wants(id_, wire::MAP)) publish_map(e);
  } else if (const auto* ssim = std::get_if<explorer::SsimEvent>(&e.body)) {
    out.mutable_ssim()->set_ssim(ssim->ssim);
    for (double f : ssim->frame_ssim) out.mutable_ssim()->add_frame_ssim(f);
    hub_.publish(id_, wire::SSIM, std::move(out));
  } else if (const auto* frames = std::get_if<explorer::FramesEvent>(&e.body)) {
    if (hub_.wants(id_, wire::FRAMES)) {
      auto* f = out.mutable_frames();
      f->set_width(std::uint32_t(frames->width));
      f->set_height(std::uint32_t(frames->height));
      f->set_frame(frames->frame.data(), frames->frame.size());
      f->set_reconstruction(frames->reconstruction.data(), frames->reconstruction.size());
      hub_.publish(id_, wire::FRAMES, std::move(out));
    }
  } else if (const auto* swap = std::get_if<explorer::ModelSwapEvent>(&e.body)) {
    out.mutable_model_swap()->set_model_id(swap->model_id);
    hub_.publish(id_, wire::EVENTS, std::move(out));
  } else if (const auto* room = std::get_if<explorer::RoomEvent>(&e.body)) {
    auto* r = out.mutable_room();
    using What = explorer::RoomEvent::What;
    r->set_what(room->what == What::entered ? wire::RoomChange::ENTERED
                : room->what == What::left  ? wire::RoomChange::LEFT
                                            : wire::RoomChange::EXPLORED);
    r->set_room_id(room->room_id);
    r->set_kind(room->kind);
    r->set_anomalous(room->anomalous);
    hub_.publish(id_, wire::EVENTS, std::move(out));
  } else if (const auto* goal = std::get_if<explorer::GoalEvent>(&e.body)) {
    auto* g = out.mutable_goal();
    g->set_x(goal->goal.x);
    g->set_y(goal->goal.y);
    g->set_cost(goal->cost);
    g->set_frontiers(std::uint32_t(goal->frontiers));
    hub_.publish(id_, wire::EVENTS, std::move(out));
  } else if (const auto* coverage = std::get_if<explorer::CoverageEvent>(&e.body)) {
    out.mutable_coverage()->set_coverage_m2(coverage->coverage_m2);
    hub_.publish(id_, wire::EVENTS, std::move(out));
  } else if (const auto* bumps = std::get_if<explorer::BumpEvent>(&e.body)) {
    out.mutable_bumps()->set_bumps(bumps->bumps);
    hub_.publish(id_, wire::EVENTS, std::move(out));
  }
}

void TrialStream::publish_map(const explorer::TrialEvent& e) {
  const planner::OccupancyGrid& grid = trial_.controller().grid();
  wire::TrialEvent out;
  out.set_tick(std::uint32_t(e.tick));
  out.set_t_s(e.t_s);
  auto* m = out.mutable_map();
  m->set_width(std::uint32_t(grid.width));
  m->set_height(std::uint32_t(grid.height));
  m->set_resolution_m(grid.resolution_m);
  m->set_origin_x(grid.origin.x);
  m->set_origin_y(grid.origin.y);
  m->set_cells_rle(proto::encode_cells_rle(grid.cells));
  hub_.publish(id_, wire::MAP, std::move(out));
}

void publish_end(StreamHub& hub, const std::string& trial_id, int tick, double t_s, const std::string& reason, const std::string& state) {
  wire::TrialEvent end;
  end.set_tick(std::uint32_t(tick));
  end.set_t_s(t_s);
  end.mutable_end()->set_reason(reason);
  end.mutable_end()->set_state(state);
  hub.publish(trial_id, wire::EVENTS, std::move(end));
}

}  // namespace vemx::server
