#pragma once
// A shipped checkpoint (model_store/defaults) as a trial takes it: for tests whose target defines
// VEMX_SHIPPED_MODELS_DIR and links vemx_model_store.

#include <string>
#include <utility>

#include "vemx/explorer/visual_memory.hpp"
#include "vemx/model_store/store.hpp"

namespace vemx::test {

inline explorer::ModelCheckpoint shipped_checkpoint(const std::string& file_name) {
  model_store::CheckpointFile file = model_store::read_checkpoint_file(std::string(VEMX_SHIPPED_MODELS_DIR) + "/" + file_name);
  return {file.manifest.id,
          file.manifest.architecture,
          file.manifest.hyperparameters,
          std::move(file.weights),
          model_store::novelty_threshold_of(file.manifest),
          model_store::novelty_threshold_score_of(file.manifest)};
}

}  // namespace vemx::test
