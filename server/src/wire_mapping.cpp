#include "wire_mapping.hpp"

#include <nlohmann/json.hpp>

#include <limits>

#include "vemx/model_store/sha256.hpp"

namespace vemx::server {

void fill(wire::ModelInfo& info, const model_store::Manifest& m, const std::vector<std::string>& tags) {
  info.set_id(m.id);
  info.set_architecture(m.architecture);
  for (const auto& t : tags) info.add_tags(t);
  info.set_input_size(std::uint32_t(m.input_size));
  info.set_training_world(m.training_world);
  info.set_steps(m.steps);
  info.set_final_ssim(m.final_ssim ? *m.final_ssim : std::numeric_limits<double>::quiet_NaN());
  info.set_created_utc(m.created_utc);
  info.set_manifest_json(model_store::to_json(m).dump());
}

void fill(wire::TrialInfo& info, const TrialRecord& r) {
  info.set_trial_id(r.id);
  info.set_state(r.state);
  info.set_world(r.world);
  info.set_condition(r.condition);
  info.set_seed(r.seed);
  info.set_minutes(r.minutes);
  info.set_model(r.model_id);
  info.set_created_utc(r.created_utc);
  info.set_sim_time_s(r.sim_time_s);
  info.set_rooms_explored(std::uint32_t(r.rooms_explored));
  info.set_anomaly_rooms_explored(std::uint32_t(r.anomaly_rooms_explored));
  info.set_end_reason(r.end_reason);
  info.set_error(r.error);
  info.set_robot(r.robot);
  info.set_memory(r.memory);
  info.set_recorded(r.recording_bytes.has_value());
  info.set_recording_bytes(r.recording_bytes.value_or(0));
}

void fill(wire::ReportHeader& h, const TrialRecord& record, const StoredReport& report, std::size_t chunk_bytes, bool include_files) {
  const nlohmann::json json = nlohmann::json::parse(report.json);
  fill(*h.mutable_trial(), record);
  const auto& s = json.at("summary");
  h.set_sim_time_s(s.value("sim_time_s", 0.0));
  h.set_wall_time_s(s.value("wall_time_s", 0.0));
  h.set_path_length_m(s.value("path_length_m", 0.0));
  h.set_coverage_m2(s.value("coverage_m2", 0.0));
  h.set_bumps(s.value("bumps", 0u));
  for (const auto& room : json.at("rooms")) {
    auto* v = h.add_rooms();
    v->set_id(room.value("id", ""));
    v->set_kind(room.value("kind", ""));
    v->set_anomalous(room.value("anomalous", false));
    v->set_explored(room.value("explored", false));
    v->set_entered_s(room.value("entered_s", 0.0));
    const auto explored_s = room.find("explored_s");
    v->set_explored_s(explored_s != room.end() && explored_s->is_number() ? explored_s->get<double>() : std::numeric_limits<double>::quiet_NaN());
    v->set_time_inside_s(room.value("time_inside_s", 0.0));
  }
  // A report larger than one chunk travels only as the file report.json.
  if (report.json.size() <= chunk_bytes) h.set_report_json(report.json);
  if (include_files) {
    auto* f = h.add_files();
    f->set_name("report.json");
    f->set_size(report.json.size());
    f->set_sha256(model_store::sha256_hex(report.json.data(), report.json.size()));
    f = h.add_files();
    f->set_name("map.png");
    f->set_size(report.png.size());
    f->set_sha256(model_store::sha256_hex(report.png.data(), report.png.size()));
    if (!report.pgm.empty()) {  // the final map as Nav2's map_saver writes it
      for (const auto& [name, bytes] : {std::pair<const char*, const std::string*>{"map.pgm", &report.pgm}, {"map.yaml", &report.yaml}}) {
        f = h.add_files();
        f->set_name(name);
        f->set_size(bytes->size());
        f->set_sha256(model_store::sha256_hex(bytes->data(), bytes->size()));
      }
    }
  }
}

void fill(wire::MemoryVersion& out, const MemoryVersion& v) {
  out.set_memory(v.memory);
  out.set_version(std::uint32_t(v.version));
  out.set_model_id(v.model_id);
  out.set_parent_model_id(v.parent_model_id);
  out.set_reason(v.reason);
  out.set_trial_id(v.trial_id);
  out.set_steps(v.steps);
  out.set_clips_learned(v.clips_learned);
  if (v.held_out_ssim) out.set_held_out_ssim(*v.held_out_ssim);
  out.set_created_utc(v.created_utc);
}

void fill(wire::MemoryInfo& out, const MemoryInfo& info) {
  out.set_name(info.name);
  out.set_architecture(info.architecture);
  out.set_created_utc(info.created_utc);
  fill(*out.mutable_current(), info.current);
  out.set_learning_trial(info.learning_trial.value_or(""));
  for (const std::string& t : info.inference_trials) out.add_inference_trials(t);
}

}  // namespace vemx::server
