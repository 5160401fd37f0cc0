#include "vemx/model_store/store.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <functional>

#include "vemx/model_store/sha256.hpp"

using namespace vemx::model_store;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path = fs::temp_directory_path() /
                  ("vemx_store_test_" + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempDir() { fs::remove_all(path); }
  ~TempDir() { fs::remove_all(path); }
};

Manifest sample(const std::string& world = "eight_rooms_empty") {
  Manifest m;
  m.architecture = "convlstm";
  m.hyperparameters = {{"frames", 10}, {"size", 64}};
  m.input_size = 64;
  m.training_world = world;
  m.steps = 1200;
  m.final_ssim = 0.951;
  m.created_utc = "2026-12-12T12:00:00Z";
  m.command = "vemx-train --model convlstm";
  return m;
}

}  // namespace

TEST(Sha256, MatchesTheStandardVectors) {
  EXPECT_EQ(sha256_hex("", 0), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc", 3), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string two_blocks = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
  EXPECT_EQ(sha256_hex(two_blocks.data(), two_blocks.size()), "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  const std::string million(1000000, 'a');
  EXPECT_EQ(sha256_hex(million.data(), million.size()), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, FedInPiecesOrFromAFileGivesTheSameDigest) {
  const std::string million(1000000, 'a');
  Sha256 hasher;
  for (std::size_t at = 0; at < million.size(); at += 999) hasher.update(million.data() + at, std::min<std::size_t>(999, million.size() - at));
  EXPECT_EQ(hasher.hex_digest(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(hasher.hex_digest(), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855") << "empty again after a digest";
  const auto file = std::filesystem::temp_directory_path() / ("vemx-sha256-" + std::to_string(::getpid()));
  std::ofstream(file, std::ios::binary) << million;
  EXPECT_EQ(sha256_file_hex(file), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  std::filesystem::remove(file);
  EXPECT_THROW(sha256_file_hex(file), std::runtime_error);
}

TEST(Manifest, AnIntegerFieldOutOfRangeOrNotAnIntegerIsRefusedNamingIt) {
  // The manifest fuzzer's first find (tests/fuzz): a float far beyond int was converted (undefined behaviour).
  const auto refusal = [](const char* key, const nlohmann::json& value) {
    nlohmann::json j = to_json(sample());
    j[key] = value;
    try {
      manifest_from_json(j);
    } catch (const StoreError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal("format_version", 7.7e69), "manifest: field 'format_version' must be an integer in [-2147483648, 2147483647]");
  EXPECT_EQ(refusal("input_size", 1.5), "manifest: field 'input_size' must be an integer in [-2147483648, 2147483647]");
  EXPECT_EQ(refusal("input_size", 2147483648u), "manifest: field 'input_size' must be an integer in [-2147483648, 2147483647]");
  EXPECT_EQ(refusal("steps", -1e300), "manifest: field 'steps' must be an integer in [-9223372036854775808, 9223372036854775807]");
  EXPECT_EQ(refusal("input_size", 2147483647), "accepted");
  EXPECT_EQ(refusal("steps", -5), "accepted");
}

TEST(ModelStore, PutResolveTagAndReopen) {
  TempDir dir;
  const std::vector<char> weights = {'w', 'e', 'i', 'g', 'h', 't', 's'};
  std::string id;
  {
    ModelStore store(dir.path);
    id = store.put(weights, sample());
    EXPECT_EQ(id, sha256_hex(weights.data(), weights.size()));
    EXPECT_EQ(store.put(weights, sample()), id) << "the same content is stored once";
    store.tag(id, "baseline-convlstm");
    EXPECT_EQ(store.resolve("baseline-convlstm"), id);
    EXPECT_EQ(store.resolve(id.substr(0, 10)), id);
    EXPECT_TRUE(fs::exists(dir.path / "objects" / (id + ".pt")));
    EXPECT_TRUE(fs::exists(dir.path / "objects" / (id + ".json")));
  }
  ModelStore reopened(dir.path);
  EXPECT_EQ(reopened.weights("baseline-convlstm"), weights);
  const Manifest m = reopened.manifest(id);
  EXPECT_EQ(m.id, id);
  EXPECT_EQ(m.steps, 1200);
  EXPECT_DOUBLE_EQ(*m.final_ssim, 0.951);
  EXPECT_EQ(reopened.tags_of(id), std::vector<std::string>{"baseline-convlstm"});
  ASSERT_EQ(reopened.list().size(), 1u);

  // A tag moves when pointed elsewhere.
  const std::vector<char> other = {'o', 't', 'h', 'e', 'r'};
  const std::string id2 = reopened.put(other, sample("eight_rooms"));
  reopened.tag(id2, "baseline-convlstm");
  EXPECT_EQ(reopened.resolve("baseline-convlstm"), id2);
  EXPECT_TRUE(reopened.tags_of(id).empty());
}

TEST(ModelStore, RefusesUnknownReferencesAndBadTags) {
  TempDir dir;
  ModelStore store(dir.path);
  EXPECT_THROW(store.resolve("baseline-vae"), StoreError);
  EXPECT_THROW(store.resolve("abc"), StoreError) << "prefixes need 8 digits";
  const std::string id = store.put({'x'}, sample());
  EXPECT_THROW(store.tag(id, "Bad Tag!"), StoreError);
  EXPECT_THROW(store.tag("nonexistent", "ok"), StoreError);
}

TEST(ModelStore, CorruptOrTruncatedWeightsAreRefused) {
  TempDir dir;
  ModelStore store(dir.path);
  const std::string id = store.put(std::vector<char>(1000, 'a'), sample());
  {
    std::ofstream truncate(dir.path / "objects" / (id + ".pt"), std::ios::binary | std::ios::trunc);
    truncate << "aaaa";
  }
  try {
    store.weights(id);
    FAIL() << "read a truncated file";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt"), std::string::npos) << e.what();
  }
}

TEST(ModelStore, ManifestsAreValidatedBeforeAnythingIsWritten) {
  TempDir dir;
  // The store knows no architecture itself: its owner says which it keeps (the server: memory's registry).
  const ArchitectureCheck known = [](const std::string& architecture) { return architecture == sample().architecture; };
  ModelStore store(dir.path, known);
  Manifest bad = sample();
  bad.architecture = "transformer";
  try {
    store.put({'x', 'y'}, bad);
    FAIL() << "stored an architecture its check does not know";
  } catch (const StoreError& e) {
    EXPECT_STREQ(e.what(), "manifest: architecture 'transformer' is unknown");
  }
  EXPECT_TRUE(store.list().empty());
  EXPECT_TRUE(fs::is_empty(dir.path / "objects"));
  EXPECT_EQ(manifest_from_json(to_json(bad)).architecture, "transformer") << "without a check, any name";
  EXPECT_THROW(manifest_from_json(to_json(bad), known), StoreError);
  bad.architecture = "";
  EXPECT_THROW(manifest_from_json(to_json(bad)), StoreError) << "but never none";
  nlohmann::json j = to_json(sample());
  j.erase("steps");
  try {
    manifest_from_json(j);
    FAIL();
  } catch (const StoreError& e) {
    EXPECT_STREQ(e.what(), "manifest: missing field 'steps'");
  }
}

TEST(Manifest, ANoveltyThresholdRoundTripsAndABadOneIsRefusedByName) {
  Manifest m = sample();
  m.id = "abc";
  EXPECT_FALSE(manifest_from_json(to_json(m)).novelty_threshold.has_value()) << "optional: older manifests have none";
  m.novelty_threshold = NoveltyThreshold{0.9358, "mean - 2.5 std of 40 held-out clips", "eight_rooms_empty drive seed 1000", 0.9575, 0.0109};
  const Manifest back = manifest_from_json(to_json(m));
  ASSERT_TRUE(back.novelty_threshold.has_value());
  EXPECT_EQ(back.novelty_threshold->ssim, 0.9358);
  EXPECT_EQ(back.novelty_threshold->rule, "mean - 2.5 std of 40 held-out clips");
  EXPECT_EQ(back.novelty_threshold->clips, "eight_rooms_empty drive seed 1000");
  EXPECT_EQ(back.novelty_threshold->held_out_mean, 0.9575);
  EXPECT_EQ(back.novelty_threshold->held_out_std, 0.0109);
  EXPECT_EQ(novelty_threshold_of(back), 0.9358);
  auto refusal = [&](const std::function<void(nlohmann::json&)>& spoil) {
    nlohmann::json j = to_json(m);
    spoil(j);
    try {
      manifest_from_json(j);
      return std::string("accepted");
    } catch (const StoreError& e) {
      return std::string(e.what());
    }
  };
  EXPECT_EQ(refusal([](nlohmann::json& j) { j["novelty_threshold"]["ssim"] = 1.5; }), "manifest: novelty_threshold.ssim 1.500000 is not in (0, 1]");
  EXPECT_EQ(refusal([](nlohmann::json& j) { j["novelty_threshold"]["ssim"] = 0.0; }), "manifest: novelty_threshold.ssim 0.000000 is not in (0, 1]");
  EXPECT_EQ(refusal([](nlohmann::json& j) { j["novelty_threshold"].erase("rule"); }), "manifest: missing field 'rule' (in novelty_threshold)");
  EXPECT_EQ(refusal([](nlohmann::json& j) { j["novelty_threshold"]["ssim"] = "high"; }),
            "manifest: field 'ssim' has the wrong type (in novelty_threshold)");
  EXPECT_EQ(refusal([](nlohmann::json& j) { j["novelty_threshold"] = 0.9; }), "manifest: field 'novelty_threshold' has the wrong type");
  EXPECT_EQ(refusal([](nlohmann::json& j) { j["novelty_threshold"]["score"] = "lagged"; }),
            "manifest: field 'score' has the wrong type (in novelty_threshold)");
}

TEST(Manifest, ANoveltyThresholdKeepsTheScoreItWasDerivedUnder) {
  Manifest m = sample();
  m.id = "abc";
  m.novelty_threshold = NoveltyThreshold{0.9066, "mean - 2.5 std of 40 held-out clips", "eight_rooms_empty drive seed 1000", 0.9494, 0.0171};
  nlohmann::json legacy = to_json(m);
  legacy["novelty_threshold"].erase("score");
  EXPECT_EQ(novelty_threshold_score_of(manifest_from_json(legacy)), (nlohmann::json{{"kind", "reconstruction"}, {"feed_order", "oldest_first"}}))
      << "a threshold from before scores was derived under the reconstruction score";
  m.novelty_threshold->score = {{"kind", "lagged"}, {"window_frames", 15}, {"lag_frames", 3}, {"scored_frame", 0}, {"align_px", 12}};
  EXPECT_EQ(novelty_threshold_score_of(manifest_from_json(to_json(m))), m.novelty_threshold->score);
  m.novelty_threshold.reset();
  EXPECT_TRUE(novelty_threshold_score_of(m).is_null()) << "no threshold, no score";
}
