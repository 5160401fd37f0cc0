// libFuzzer target: the checkpoint manifest parser (a .pt.json, UploadModel.manifest_json). Invariants: a
// text is a manifest or is refused with a std::exception; a manifest written back parses to the same JSON.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string>

#include "vemx/model_store/store.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto known = [](const std::string& architecture) { return architecture == "convlstm" || architecture == "vae"; };
  vemx::model_store::Manifest manifest;
  try {
    manifest = vemx::model_store::manifest_from_json(nlohmann::json::parse(data, data + size), known);
  } catch (const std::exception&) {
    return 0;
  }
  const nlohmann::json written = vemx::model_store::to_json(manifest);
  if (vemx::model_store::to_json(vemx::model_store::manifest_from_json(written, known)) != written) std::abort();
  return 0;
}
