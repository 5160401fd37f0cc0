#pragma once
// The wire form of the server's records: stored trials, models and reports into their protocol messages
// (proto/vemx.proto). No decisions here, only the mapping, so that a field is mapped in one place.

#include <string>
#include <vector>

#include "vemx.pb.h"
#include "vemx/model_store/store.hpp"
#include "vemx/server/memory_registry.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

/// ModelInfo: the manifest's fields (`final_ssim` NaN when not measured), the tags and the manifest itself.
void fill(wire::ModelInfo& info, const model_store::Manifest& manifest, const std::vector<std::string>& tags);
/// TrialInfo: the stored record as it is (live progress already merged in by the trial manager).
void fill(wire::TrialInfo& info, const TrialRecord& record);
/// MemoryVersion and MemoryInfo: the registry's records as they are.
void fill(wire::MemoryVersion& out, const MemoryVersion& version);
void fill(wire::MemoryInfo& out, const MemoryInfo& info);
/// ReportHeader from a stored report (PROTOCOL.md §7): the trial, the summary and rooms read from the report's
/// JSON, the JSON itself when it fits one chunk of `chunk_bytes`, and with `include_files` the name, size and
/// sha256 of report.json and map.png. Throws when the stored JSON does not parse (a server fault).
void fill(wire::ReportHeader& header, const TrialRecord& record, const StoredReport& report, std::size_t chunk_bytes, bool include_files);

}  // namespace vemx::server
