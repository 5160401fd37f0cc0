// The protocol's requests without a socket: RequestHandler driven with Envelopes and a connection's state.
// The handshake and auth rules, each request's refusals as PROTOCOL.md words them (the manual's sentence is
// quoted beside each), an upload in pieces, an answer too large for a frame, the one mapping of failure
// types to wire codes, and a deterministic fuzz loop: whatever arrives, the handler answers with a code the
// manual documents for that request, and never throws or crashes.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "../support/handler_harness.hpp"
#include "../support/test_worlds.hpp"
#include "vemx/mcap/mcap.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/proto/frame.hpp"
#include "vemx/server/data_lock.hpp"
#include "vemx/server/errors.hpp"
#include "vemx/server/request_handler.hpp"

using namespace vemx;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using B = wire::Envelope::BodyCase;
using test_support::Harness;
using test_support::Peer;
using test_support::request;

namespace {

wire::Envelope status_request(std::uint64_t id = 2) {
  return request(id, [](wire::Envelope& e) { e.mutable_status_request(); });
}

wire::Envelope start_trial(const std::string& world, const std::string& condition, double minutes, const std::string& model = "",
                           std::map<std::string, std::string> options = {}) {
  return request(3, [&](wire::Envelope& e) {
    auto* s = e.mutable_start_trial();
    s->set_world(world);
    s->set_condition(condition);
    s->set_minutes(minutes);
    s->set_model(model);
    for (const auto& [k, v] : options) (*s->mutable_options())[k] = v;
  });
}

wire::Envelope swap_model(const std::string& model, const std::string& role, const std::string& trial_id) {
  return request(4, [&](wire::Envelope& e) {
    e.mutable_swap_model()->set_model(model);
    e.mutable_swap_model()->set_role(role);
    e.mutable_swap_model()->set_trial_id(trial_id);
  });
}

wire::Envelope upload_model(std::uint64_t size, const std::string& sha256, const std::string& manifest, const std::string& tag = "") {
  return request(10, [&](wire::Envelope& e) {
    auto* u = e.mutable_upload_model();
    u->set_size(size);
    u->set_sha256(sha256);
    u->set_manifest_json(manifest);
    u->set_tag(tag);
  });
}

wire::Envelope upload_chunk(std::uint64_t id, std::uint64_t upload_id, std::uint64_t offset, const std::string& data, bool last) {
  return request(id, [&](wire::Envelope& e) {
    auto* c = e.mutable_upload_chunk();
    c->set_upload_id(upload_id);
    c->set_offset(offset);
    c->set_data(data);
    c->set_last(last);
  });
}

std::string manifest_json(server::ServerState& s, const std::string& reference) { return model_store::to_json(s.models.manifest(reference)).dump(); }

std::string sha256_of(const std::string& bytes) { return model_store::sha256_hex(bytes.data(), bytes.size()); }

/// PROTOCOL.md §4, written from its lists, not from the server's access_of().
server::Access manual_access(B body) {
  // "Mutating: StartTrial, StopTrial, UploadModel, UploadChunk, TagModel, SwapModel, CreateMemory, SnapshotMemory,
  // ResetMemory, DeleteMemory."
  for (B b : {B::kStartTrial, B::kStopTrial, B::kUploadModel, B::kUploadChunk, B::kTagModel, B::kSwapModel, B::kCreateMemory, B::kSnapshotMemory,
              B::kResetMemory, B::kDeleteMemory})
    if (body == b) return server::Access::mutating;
  // "Read-only: StatusRequest, ListTrials, Subscribe, GetReport, ListModels, DownloadModel, ListMemories, GetMemoryHistory."
  for (B b :
       {B::kStatusRequest, B::kListTrials, B::kSubscribe, B::kGetReport, B::kListModels, B::kDownloadModel, B::kListMemories, B::kGetMemoryHistory})
    if (body == b) return server::Access::read;
  return server::Access::open;  // "Never checked: Hello, Unsubscribe"
}

/// One envelope for each request a client may send, every field left empty.
std::vector<wire::Envelope> every_request() {
  std::vector<wire::Envelope> out;
  for (int field : {20, 30, 32, 34, 40, 42, 50, 60, 62, 64, 66, 68, 70, 80, 82, 84, 86, 88, 90}) {
    wire::Envelope e;
    e.set_request_id(std::uint64_t(field));
    const auto* d = wire::Envelope::descriptor()->FindFieldByNumber(field);
    e.GetReflection()->MutableMessage(&e, d);
    out.push_back(e);
  }
  return out;
}

}  // namespace

// ---- the one mapping -----------------------------------------------------------------------------------

TEST(WireCode, EachFailureTypeHasTheCodeOfPROTOCOLsSection9) {
  using server::wire_code;
  EXPECT_EQ(wire_code(InvalidArgument("f", "r")), wire::INVALID_ARGUMENT);
  EXPECT_EQ(wire_code(std::invalid_argument("a library's refused value")), wire::INVALID_ARGUMENT);
  EXPECT_EQ(wire_code(IncompatibleModel("model", "r")), wire::INCOMPATIBLE_MODEL) << "not its base's INVALID_ARGUMENT";
  EXPECT_EQ(wire_code(NotFound("trial_id", "r")), wire::NOT_FOUND);
  EXPECT_EQ(wire_code(FailedPrecondition("r")), wire::FAILED_PRECONDITION);
  EXPECT_EQ(wire_code(server::Unauthenticated("r")), wire::UNAUTHENTICATED);
  EXPECT_EQ(wire_code(server::HelloRequired("r")), wire::HELLO_REQUIRED);
  EXPECT_EQ(wire_code(server::VersionMismatch("r")), wire::VERSION_MISMATCH);
  EXPECT_EQ(wire_code(server::UnknownMessage("r")), wire::UNKNOWN_MESSAGE);
  EXPECT_EQ(wire_code(server::ChecksumMismatch("r")), wire::CHECKSUM_MISMATCH);
  EXPECT_EQ(wire_code(server::QueueFull("r")), wire::QUEUE_FULL);
  EXPECT_EQ(wire_code(server::ShuttingDown("r")), wire::SHUTTING_DOWN);
  EXPECT_EQ(wire_code(server::Internal("r")), wire::INTERNAL);
  EXPECT_EQ(wire_code(server::AlreadyExists("r")), wire::ALREADY_EXISTS);
  EXPECT_EQ(wire_code(proto::FrameError(wire::FRAME_TOO_LARGE, "r")), wire::FRAME_TOO_LARGE);
  EXPECT_EQ(wire_code(proto::FrameError(wire::NOT_AN_ENVELOPE, "r")), wire::NOT_AN_ENVELOPE);
  EXPECT_EQ(wire_code(model_store::StoreError("index: disk I/O error")), wire::INTERNAL) << "untyped: a server fault";
  EXPECT_EQ(wire_code(std::runtime_error("r")), wire::INTERNAL);
  EXPECT_EQ(wire_code(std::bad_alloc()), wire::INTERNAL);
}

// ---- handshake and authentication (§3, §4) --------------------------------------------------------------

TEST(Handshake, HelloComesFirstOnceAndMustOfferVersionOne) {
  Harness h("handshake");
  {
    Peer p(h.handler());
    // "any other request before Hello | HELLO_REQUIRED | stays open; send Hello next"
    for (const auto& r : every_request()) {
      const auto a = p.answers(r);
      ASSERT_EQ(a.size(), 1u);
      EXPECT_EQ(a[0].error().code(), wire::HELLO_REQUIRED) << r.DebugString();
      EXPECT_EQ(a[0].request_id(), r.request_id()) << "under the request's id";
    }
    // "an Envelope with no (known) body before Hello | UNKNOWN_MESSAGE"
    EXPECT_EQ(p.code(request(7, [](wire::Envelope&) {})), wire::UNKNOWN_MESSAGE);
    // "Bodies only a server sends (Welcome, Status, TrialStarted, Error, TrialEvent, ...) are refused from a
    // client with UNKNOWN_MESSAGE"
    EXPECT_EQ(p.code(request(8, [](wire::Envelope& e) { e.mutable_welcome(); })), wire::UNKNOWN_MESSAGE);
    // "A payload that does not parse as an Envelope is answered with NOT_AN_ENVELOPE (request id 0)"
    const auto garbage = p.feed(std::string("\xff\xff\xff", 3));
    ASSERT_EQ(garbage.size(), 1u);
    EXPECT_EQ(garbage[0].error().code(), wire::NOT_AN_ENVELOPE);
    EXPECT_EQ(garbage[0].request_id(), 0u);
    // "N = 0 is a valid frame (an Envelope with no body) and is answered with UNKNOWN_MESSAGE"
    const auto empty = p.feed("");
    ASSERT_EQ(empty.size(), 1u);
    EXPECT_EQ(empty[0].error().code(), wire::UNKNOWN_MESSAGE);
    // "a body this server does not know": request id 5 and field 999, which no Envelope has
    const auto unknown = p.feed(std::string("\x08\x05\xb8\x3e\x01", 5));
    ASSERT_EQ(unknown.size(), 1u);
    EXPECT_EQ(unknown[0].error().code(), wire::UNKNOWN_MESSAGE);
    EXPECT_EQ(unknown[0].request_id(), 5u);

    const wire::Welcome w = p.hello();
    EXPECT_TRUE(w.authenticated()) << "the server has no token: every operation is allowed";
    EXPECT_EQ(w.capabilities_size(), 11);
    EXPECT_EQ(w.max_frame_bytes(), 16u << 20);
    // "a second Hello | HELLO_REQUIRED | stays open; the first Hello's outcome stands"
    wire::Envelope again = request(9, [](wire::Envelope& e) { e.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1); });
    EXPECT_EQ(p.code(again), wire::HELLO_REQUIRED);
    EXPECT_TRUE(p.state().authenticated);
    EXPECT_TRUE(p.one(status_request()).has_status());
    EXPECT_EQ(p.code(request(8, [](wire::Envelope& e) { e.mutable_trial_started(); })), wire::UNKNOWN_MESSAGE);
    EXPECT_FALSE(p.state().close_after_answers);
  }
  {
    Peer p(h.handler());
    // "versions lacks 1 | VERSION_MISMATCH (request id of the Hello) | closed after the error is written"
    const auto a = p.answers(request(5, [](wire::Envelope& e) { e.mutable_hello()->add_versions(wire::ProtocolVersion(2)); }));
    ASSERT_EQ(a.size(), 1u);
    EXPECT_EQ(a[0].error().code(), wire::VERSION_MISMATCH);
    EXPECT_EQ(a[0].request_id(), 5u);
    EXPECT_TRUE(p.state().close_after_answers);
  }
}

TEST(Auth, MutatingOperationsNeedTheTokenReadsOnlyWhenConfiguredUnsubscribeNever) {
  for (const bool reads_need_token : {false, true}) {
    Harness h(reads_need_token ? "auth-reads" : "auth", [&](server::ServerConfig& c, const fs::path& dir) {
      std::ofstream(dir / "token") << "s3cret \t\r\n";
      fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);
      c.token_file = dir / "token";
      c.reads_need_token = reads_need_token;
    });
    Peer anonymous(h.handler()), wrong(h.handler()), right(h.handler());
    // "a wrong or missing token (server with a token) | not an error: Welcome.authenticated = false"
    EXPECT_FALSE(anonymous.hello().authenticated());
    EXPECT_FALSE(wrong.hello("s3cre").authenticated());
    EXPECT_TRUE(right.hello("s3cret").authenticated()) << "trailing spaces, tabs and \\r removed";
    for (const auto& r : every_request()) {
      const server::Access access = manual_access(r.body_case());
      const bool needs = access == server::Access::mutating || (access == server::Access::read && reads_need_token);
      for (Peer* p : {&anonymous, &wrong}) {
        const wire::ErrorCode code = p->code(r);
        if (needs) {
          EXPECT_EQ(code, wire::UNAUTHENTICATED) << r.DebugString();
        } else {
          EXPECT_NE(code, wire::UNAUTHENTICATED) << r.DebugString();
        }
      }
      EXPECT_NE(right.code(r), wire::UNAUTHENTICATED) << r.DebugString();
    }
    // "Mutating: StartTrial, StopTrial, UploadModel, UploadChunk, TagModel, SwapModel"
    for (B b : {B::kStartTrial, B::kStopTrial, B::kUploadModel, B::kUploadChunk, B::kTagModel, B::kSwapModel})
      EXPECT_EQ(server::access_of(b), server::Access::mutating) << int(b);
    // "Read-only: StatusRequest, ListTrials, Subscribe, GetReport, ListModels, DownloadModel"
    for (B b : {B::kStatusRequest, B::kListTrials, B::kSubscribe, B::kGetReport, B::kListModels, B::kDownloadModel})
      EXPECT_EQ(server::access_of(b), server::Access::read) << int(b);
    // "Never checked: Hello, Unsubscribe"
    EXPECT_EQ(server::access_of(B::kHello), server::Access::open);
    EXPECT_EQ(server::access_of(B::kUnsubscribe), server::Access::open);
    EXPECT_EQ(anonymous.code(request(6, [](wire::Envelope& e) { e.mutable_unsubscribe()->set_subscription_id(1ull << 40); })), wire::NOT_FOUND);
  }
}

// ---- each request's refusals, in the manual's words ----------------------------------------------------

class Requests : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    harness_ = new Harness("requests");
    peer_ = new Peer(harness_->handler());
    peer_->hello();
    // A long frontier trial keeps the only worker busy, so that the trials started after it stay queued.
    const auto started = peer_->one(start_trial("eight_rooms", "frontier", 600.0));
    ASSERT_TRUE(started.has_trial_started()) << started.DebugString();
    busy_ = started.trial_started().trial_id();
    const auto deadline = std::chrono::steady_clock::now() + 60s;  // until the worker has taken it
    while (harness_->state().manager.counts().running == 0 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
    ASSERT_EQ(harness_->state().manager.counts().running, 1u);
    // A stored convlstm model whose weights are not a PyTorch archive.
    auto manifest = harness_->state().models.manifest("baseline-convlstm");
    const std::string junk = "not a pytorch archive";
    unloadable_ = harness_->state().models.put({junk.begin(), junk.end()}, manifest);
  }
  static void TearDownTestSuite() {
    delete peer_;
    delete harness_;
  }
  static Peer& peer() { return *peer_; }
  static server::ServerState& state() { return harness_->state(); }
  /// A trial queued behind the busy one (the queue holds 2).
  static std::string queued(const std::string& condition) {
    const auto a = peer().one(start_trial("eight_rooms", condition, 1.0));
    EXPECT_TRUE(a.has_trial_started()) << a.DebugString();
    return a.trial_started().trial_id();
  }
  static void stop(const std::string& id) {
    peer().one(request(5, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(id); }));
  }

  static inline Harness* harness_ = nullptr;
  static inline Peer* peer_ = nullptr;
  static inline std::string busy_;
  static inline std::string unloadable_;
};

TEST_F(Requests, StartTrialIsCheckedInTheOrderOfSection5_2) {
  // 1 "world is a shipped world name | NOT_FOUND" (first, even with every later field wrong too)
  EXPECT_EQ(peer().code(start_trial("atlantis", "telepathy", -1.0, "nothing")), wire::NOT_FOUND);
  // 2 "condition is one of frontier, vae, lstm-inference, lstm-learning | INVALID_ARGUMENT"
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "telepathy", 1.0)), wire::INVALID_ARGUMENT);
  // 3 "minutes: 0 means the server's default (12); otherwise finite, > 0 and <= max_minutes | INVALID_ARGUMENT"
  for (double minutes : {-1.0, std::nan(""), std::numeric_limits<double>::infinity(), 1441.0})
    EXPECT_EQ(peer().code(start_trial("eight_rooms", "frontier", minutes)), wire::INVALID_ARGUMENT) << minutes;
  // 4 "each options entry names a trial setting and parses as its type (message options.NAME: ...)"
  auto a = peer().answers(start_trial("eight_rooms", "frontier", 1.0, "", {{"curiosity.mode", "x"}}));
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].error().code(), wire::INVALID_ARGUMENT);
  EXPECT_EQ(a[0].error().message().rfind("options.curiosity.mode: ", 0), 0u) << a[0].error().message();
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "frontier", 1.0, "", {{"colour", "blue"}})), wire::INVALID_ARGUMENT);
  // 5 "frontier takes no model, so a non-empty model is refused | INVALID_ARGUMENT"
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "frontier", 1.0, "baseline-vae")), wire::INVALID_ARGUMENT);
  //   "An unknown or ambiguous reference ... | NOT_FOUND"
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "lstm-inference", 1.0, "no-such-model")), wire::NOT_FOUND);
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "lstm-inference", 1.0, "0000")), wire::NOT_FOUND);
  //   "the model's architecture must be the condition's | INCOMPATIBLE_MODEL"
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "vae", 1.0, "baseline-convlstm")), wire::INCOMPATIBLE_MODEL);
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "lstm-learning", 1.0, "baseline-vae")), wire::INCOMPATIBLE_MODEL);
  //   "the weights must load into that architecture with the manifest's hyperparameters | INCOMPATIBLE_MODEL"
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "lstm-inference", 1.0, unloadable_)), wire::INCOMPATIBLE_MODEL);
  // 6 "the resulting trial configuration is valid (e.g. tick_hz in [1, 1000]) ... | INVALID_ARGUMENT"
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "frontier", 1.0, "", {{"tick_hz", "0"}})), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "frontier", 1.0, "", {{"curiosity.ssim_threshold", "2"}})), wire::INVALID_ARGUMENT)
      << "checked for every condition, frontier included";
  // 8 "the queue has room: refused when the trials already waiting ... number queue_capacity | QUEUE_FULL"
  const std::string first = queued("frontier"), second = queued("frontier");
  EXPECT_EQ(peer().code(start_trial("eight_rooms", "frontier", 1.0)), wire::QUEUE_FULL);
  stop(first);
  stop(second);
}

/// A StartTrial for a robot: `fill` sets the robot fields on a frontier trial of one minute.
template <typename F>
wire::Envelope start_robot_trial(const std::string& world, F&& fill) {
  wire::Envelope e = start_trial(world, "frontier", 1.0);
  fill(*e.mutable_start_trial());
  return e;
}

/// The error an answer carries, as "CODE message".
std::string error_of(const wire::Envelope& answer) {
  return answer.has_error() ? wire::ErrorCode_Name(answer.error().code()) + " " + answer.error().message() : "no error";
}

TEST_F(Requests, BoundsThatKeepATrialFromHangingAndMessagesThatStayUtf8) {
  // §5.2 step 6: "a value out of range fails step 6 with NAME: must ..."
  auto refusal = [](const std::string& name, const std::string& value) {
    return error_of(peer().one(start_trial("eight_rooms", "frontier", 0.05, "", {{name, value}})));
  };
  EXPECT_EQ(refusal("exploration.costmap.inflation_radius_m", "1e6"),
            "INVALID_ARGUMENT exploration.costmap.inflation_radius_m: must be in (0, 10] m");
  EXPECT_EQ(refusal("exploration.costmap.inflation_radius_m", "10.001"),
            "INVALID_ARGUMENT exploration.costmap.inflation_radius_m: must be in (0, 10] m");
  EXPECT_EQ(refusal("exploration.costmap.safety_margin_m", "5.5"), "INVALID_ARGUMENT exploration.costmap.safety_margin_m: must be in [0, 5] m");
  EXPECT_EQ(refusal("exploration.progress_timeout", "inf"), "INVALID_ARGUMENT exploration.progress_timeout: must be positive")
      << "no setting takes an infinity";
  EXPECT_EQ(refusal("curiosity.sample_lifetime_s", "inf"), "INVALID_ARGUMENT curiosity.sample_lifetime_s: must be positive");
  EXPECT_EQ(refusal("tick_hz", "1e-300"), "INVALID_ARGUMENT tick_hz: must be in [1, 1000] Hz") << "named as itself, not time_series_hz";
  for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
           {"exploration.costmap.inflation_radius_m", "10"}, {"exploration.progress_timeout", "1e9"}, {"tick_hz", "1"}}) {
    const auto a = peer().one(start_trial("eight_rooms", "frontier", 0.05, "", {{name, value}}));
    ASSERT_TRUE(a.has_trial_started()) << name << "=" << value << " is in range: " << a.DebugString();
    stop(a.trial_started().trial_id());
  }
  // "minutes ... must last at least one tick"
  EXPECT_EQ(error_of(peer().one(start_trial("eight_rooms", "frontier", 1e-4))),
            "INVALID_ARGUMENT minutes: must last at least one tick (0.1 s of robot time at tick_hz 10)");
  EXPECT_EQ(error_of(peer().one(start_trial("eight_rooms", "frontier", 1e-300))).substr(0, 34), "INVALID_ARGUMENT minutes: must las");
  // minutes beyond max_minutes, and an unknown setting: numbers as a person writes them (it read "(0,
  // 1440.000000]"), and the nearest names with where to find them all.
  EXPECT_EQ(error_of(peer().one(start_trial("eight_rooms", "frontier", 1441.0))), "INVALID_ARGUMENT minutes: must be in (0, 1440]");
  EXPECT_EQ(error_of(peer().one(start_trial("eight_rooms", "frontier", 1.0, "", {{"exploration.frontier.gain_scal", "2"}}))),
            "INVALID_ARGUMENT options.exploration.frontier.gain_scal: no such trial setting; did you mean exploration.frontier.gain_scale? "
            "(vemx-server --print-config lists them all under trial:)");
  const auto one_tick = peer().one(start_trial("eight_rooms", "frontier", 0.1 / 60.0 * 1.0000001));
  ASSERT_TRUE(one_tick.has_trial_started()) << one_tick.DebugString();
  stop(one_tick.trial_started().trial_id());
  // §5.3 "ListTrials limit (0 -> 100, at most 100 000; above: INVALID_ARGUMENT)"
  EXPECT_EQ(error_of(peer().one(request(6, [](wire::Envelope& e) { e.mutable_list_trials()->set_limit(100001); }))),
            "INVALID_ARGUMENT list_trials.limit: must be at most 100000 (0: 100)");
  EXPECT_TRUE(peer().one(request(6, [](wire::Envelope& e) { e.mutable_list_trials()->set_limit(100000); })).has_trial_list());
  // §9 "A message is at most 1024 bytes of UTF-8": a manifest of 2000 "ü" (two bytes each) the JSON parser
  // quotes, cut anywhere; the frame must still decode (Peer decodes every answer with protobuf, which
  // refuses a string that is not UTF-8)
  std::string umlauts;
  for (int i = 0; i < 2000; ++i) umlauts += "\xC3\xBC";
  const auto u = peer().answers(upload_model(10, std::string(64, 'a'), "{\"architecture\": " + umlauts));
  ASSERT_EQ(u.size(), 1u);
  EXPECT_EQ(u[0].error().code(), wire::INVALID_ARGUMENT);
  EXPECT_LE(u[0].error().message().size(), server::RequestHandler::kMaxErrorMessageBytes + 3);
  // bytes that are no UTF-8 at all, quoted back (a trial id): replaced, not passed on
  const auto bad = peer().answers(request(7, [](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(std::string("t\xFF\xC3", 3)); }));
  ASSERT_EQ(bad.size(), 1u);
  EXPECT_EQ(bad[0].error().code(), wire::NOT_FOUND);
}

TEST_F(Requests, TheRobotFieldsOfSection5_2OnAServerThatDrivesTheSimulatorOnly) {
  // Step 0: "robot is a kind this server drives ... FAILED_PRECONDITION".
  EXPECT_EQ(error_of(peer().one(start_robot_trial("eight_rooms", [](wire::StartTrial& s) { s.set_robot("ros2"); }))),
            "FAILED_PRECONDITION robot: this server does not drive 'ros2' robots (it drives: sim; its config's `robots` list says which it may "
            "drive)");
  EXPECT_EQ(peer().code(start_robot_trial("eight_rooms", [](wire::StartTrial& s) { s.set_robot("tank"); })), wire::FAILED_PRECONDITION);
  // Step 4b: "sim takes no domain, ros_namespace, rooms_yaml or robot. option (message names the field)".
  EXPECT_EQ(error_of(peer().one(start_robot_trial("eight_rooms", [](wire::StartTrial& s) { s.set_domain(0); }))),
            "INVALID_ARGUMENT robot.domain: the simulator has no DDS domain (that is for a ros2 robot)");
  EXPECT_EQ(error_of(peer().one(start_robot_trial("eight_rooms", [](wire::StartTrial& s) { s.set_ros_namespace("tb3_0"); }))),
            "INVALID_ARGUMENT robot.namespace: the simulator has no ROS namespace (that is for a ros2 robot)");
  EXPECT_EQ(error_of(peer().one(start_robot_trial(
                "eight_rooms",
                [](wire::StartTrial& s) {
    s.set_robot("sim");
    s.set_rooms_yaml("rooms: []");
                }))),
            "INVALID_ARGUMENT robot.rooms: the simulator knows its world's rooms; a rooms file is for a ros2 robot");
  EXPECT_EQ(error_of(peer().one(start_trial("eight_rooms", "frontier", 1.0, "", {{"robot.sensor_timeout_s", "2"}}))),
            "INVALID_ARGUMENT options.robot.sensor_timeout_s: the simulator has no robot settings");
}

TEST(Robots, AServerAllowedToDriveROS2AdvertisesItAndChecksTheRobotFields) {
  Harness harness("robots", [](server::ServerConfig& c, const fs::path&) { c.robots = {"sim", "ros2"}; });
  Peer peer(harness.handler());
  const wire::Welcome welcome = peer.hello();
  const std::vector<std::string> capabilities(welcome.capabilities().begin(), welcome.capabilities().end());
  // "sim, then robot:ros2 only where the server's config lets it drive a ROS 2 robot, condition:frontier, ..."
  const auto sim = std::find(capabilities.begin(), capabilities.end(), "sim");
  ASSERT_NE(sim, capabilities.end());
  ASSERT_NE(sim + 1, capabilities.end());
  EXPECT_EQ(*(sim + 1), "robot:ros2");
  EXPECT_EQ(*(sim + 2), "condition:frontier");
  auto ros2 = [](std::function<void(wire::StartTrial&)> more = {}) {
    return [more](wire::StartTrial& s) {
      s.set_robot("ros2");
      s.set_domain(59);  // a domain no test publishes on: a trial that ran would fail after robot.connect_timeout_s
      if (more) more(s);
    };
  };
  // Step 1 for ros2: "a label for the building (1-64 letters, digits, _, -, .)" (INVALID_ARGUMENT).
  EXPECT_EQ(peer.code(start_robot_trial("../etc", ros2())), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer.code(start_robot_trial(std::string(65, 'b'), ros2())), wire::INVALID_ARGUMENT);
  // Step 4b: the rooms file, the namespace, each robot.NAME option.
  EXPECT_EQ(error_of(peer.one(start_robot_trial(
                "lab", ros2([](wire::StartTrial& s) { s.set_rooms_yaml("rooms:\n  - id: hall\n    polygon: [[0, 0], [1, 0]]\n"); })))),
            "INVALID_ARGUMENT rooms: room 1: polygon: needs a list of at least 3 [x, y] vertices");
  EXPECT_EQ(error_of(peer.one(start_robot_trial("lab", ros2([](wire::StartTrial& s) { s.set_rooms_yaml(std::string((1u << 20) + 1, '#')); })))),
            "INVALID_ARGUMENT rooms_yaml: a rooms file of 1048577 bytes, more than 1 MiB");
  EXPECT_EQ(error_of(peer.one(start_robot_trial("lab", ros2([](wire::StartTrial& s) { s.set_ros_namespace("tb3 0"); })))),
            "INVALID_ARGUMENT robot.namespace: must be a ROS 2 namespace (letters, digits, '_' and '/')");
  EXPECT_EQ(error_of(peer.one(
                start_robot_trial("lab", ros2([](wire::StartTrial& s) { (*s.mutable_options())["robot.sensor_timeout_s"] = std::string("0"); })))),
            "INVALID_ARGUMENT options.robot.sensor_timeout_s: must be positive");
  EXPECT_EQ(error_of(peer.one(start_robot_trial("lab", ros2([](wire::StartTrial& s) { (*s.mutable_options())["robot.colour"] = "red"; })))),
            "INVALID_ARGUMENT options.robot.colour: no such robot setting (vemx-server --print-config lists them)");
  EXPECT_EQ(peer.code(start_robot_trial("lab", ros2([](wire::StartTrial& s) { s.set_domain(233); }))), wire::INVALID_ARGUMENT);
  // Step 6b: "one trial at a time per physical robot ... refused naming it".
  const auto first =
      peer.one(start_robot_trial("lab", ros2([](wire::StartTrial& s) { (*s.mutable_options())["robot.connect_timeout_s"] = std::string("3"); })));
  ASSERT_TRUE(first.has_trial_started()) << first.DebugString();
  EXPECT_EQ(error_of(peer.one(start_robot_trial("lab", ros2()))), "FAILED_PRECONDITION robot: ros2 domain 59 namespace / is taken by trial " +
                                                                      first.trial_started().trial_id() +
                                                                      " (one trial at a time per robot; stop it first)");
  // Another namespace on the same domain is another robot.
  EXPECT_TRUE(peer.one(start_robot_trial("lab", ros2([](wire::StartTrial& s) {
                                           s.set_ros_namespace("tb3_1");
                                           (*s.mutable_options())["robot.connect_timeout_s"] = "0.2";
                                         })))
                  .has_trial_started());
}

TEST_F(Requests, StopTrialGetReportAndSubscribeRefusals) {
  const std::string id = queued("frontier");
  auto stop_trial = [](const std::string& trial) { return request(5, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(trial); }); };
  auto get_report = [](const std::string& trial) { return request(6, [&](wire::Envelope& e) { e.mutable_get_report()->set_trial_id(trial); }); };
  // "a queued trial is removed and becomes cancelled at once (answer state: cancelled)"
  EXPECT_EQ(peer().one(stop_trial(id)).trial_stopping().state(), "cancelled");
  // "A trial that has already ended: FAILED_PRECONDITION; an unknown id: NOT_FOUND."
  EXPECT_EQ(peer().code(stop_trial(id)), wire::FAILED_PRECONDITION);
  EXPECT_EQ(peer().code(stop_trial("t999999")), wire::NOT_FOUND);
  // "Trials that are queued, running, failed or cancelled have no report: FAILED_PRECONDITION."
  EXPECT_EQ(peer().code(get_report(id)), wire::FAILED_PRECONDITION);
  EXPECT_EQ(peer().code(get_report(busy_)), wire::FAILED_PRECONDITION);
  EXPECT_EQ(peer().code(get_report("t999999")), wire::NOT_FOUND);

  auto subscribe = [](const std::string& trial, std::vector<int> streams, double period) {
    return request(7, [&](wire::Envelope& e) {
      e.mutable_subscribe()->set_trial_id(trial);
      for (int s : streams) e.mutable_subscribe()->add_streams(wire::Stream(s));
      e.mutable_subscribe()->set_map_period_s(period);
    });
  };
  // "streams: any of SSIM 1 ... FRAMES 5, MEMORY 6 ... Another value: INVALID_ARGUMENT"
  EXPECT_EQ(peer().code(subscribe("", {7}, 0.0)), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(subscribe("", {0}, 0.0)), wire::INVALID_ARGUMENT);
  // "map_period_s: ... otherwise at least 0.2 s and finite, else INVALID_ARGUMENT (checked even without MAP)"
  EXPECT_EQ(peer().code(subscribe("", {1}, 0.1)), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(subscribe("", {1}, std::numeric_limits<double>::infinity())), wire::INVALID_ARGUMENT);
  // "trial_id: one trial (must exist: NOT_FOUND)"
  EXPECT_EQ(peer().code(subscribe("t999999", {}, 0.0)), wire::NOT_FOUND);
  // "Subscribing to a trial that has already ended succeeds and delivers nothing"
  const auto subscribed = peer().one(subscribe(id, {}, 0.0));
  ASSERT_TRUE(subscribed.has_subscribed()) << subscribed.DebugString();
  // "Unsubscribe ... of the same connection (NOT_FOUND for any other id)"
  const auto unsubscribe =
      request(8, [&](wire::Envelope& e) { e.mutable_unsubscribe()->set_subscription_id(subscribed.subscribed().subscription_id()); });
  {
    Peer other(harness_->handler());
    other.hello();
    EXPECT_EQ(other.code(unsubscribe), wire::NOT_FOUND);
  }
  EXPECT_TRUE(peer().one(unsubscribe).has_unsubscribed());
  EXPECT_EQ(peer().code(unsubscribe), wire::NOT_FOUND) << "ended already";
}

TEST_F(Requests, ModelsTagAndSwapRefusals) {
  auto tag_model = [](const std::string& model, const std::string& tag) {
    return request(9, [&](wire::Envelope& e) {
      e.mutable_tag_model()->set_model(model);
      e.mutable_tag_model()->set_tag(tag);
    });
  };
  auto download = [](const std::string& model) { return request(11, [&](wire::Envelope& e) { e.mutable_download_model()->set_model(model); }); };
  EXPECT_EQ(peer().code(download("no-such-model")), wire::NOT_FOUND);
  // "ModelHeader{model, size}, then the chunks of one file named <id>.pt": contiguous, the last one marked.
  const auto files = peer().answers(download("baseline-convlstm"));
  ASSERT_GE(files.size(), 2u);
  ASSERT_TRUE(files[0].has_model_header());
  std::string weights;
  for (std::size_t i = 1; i < files.size(); ++i) {
    ASSERT_TRUE(files[i].has_file_chunk());
    EXPECT_EQ(files[i].file_chunk().offset(), weights.size());
    EXPECT_EQ(files[i].file_chunk().last(), i + 1 == files.size());
    weights += files[i].file_chunk().data();
  }
  EXPECT_EQ(weights.size(), files[0].model_header().size());
  EXPECT_EQ(sha256_of(weights), files[0].model_header().model().id()) << "the weights' SHA-256 is model.id";

  // TagModel: NOT_FOUND, INVALID_ARGUMENT (tag), INCOMPATIBLE_MODEL ("Pointing a role at a model of the
  // other architecture is INCOMPATIBLE_MODEL, in TagModel, UploadModel and SwapModel alike")
  EXPECT_EQ(peer().code(tag_model("no-such-model", "x")), wire::NOT_FOUND);
  for (const std::string& tag : std::vector<std::string>{"", "Upper", std::string(65, 'a'), "with space"})
    EXPECT_EQ(peer().code(tag_model("baseline-vae", tag)), wire::INVALID_ARGUMENT) << tag;
  EXPECT_EQ(peer().code(tag_model("baseline-vae", "baseline-convlstm")), wire::INCOMPATIBLE_MODEL);
  EXPECT_TRUE(peer().one(tag_model("baseline-vae", "my-vae")).has_model_tagged());

  // SwapModel with trial_id empty: "the model must exist (NOT_FOUND), role must be a role (INVALID_ARGUMENT
  // otherwise), the model must fit it (INCOMPATIBLE_MODEL)"
  EXPECT_EQ(peer().code(swap_model("no-such-model", "baseline-vae", "")), wire::NOT_FOUND);
  EXPECT_EQ(peer().code(swap_model("baseline-vae", "no-role", "")), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().answers(swap_model("baseline-vae", "no-role", "")).at(0).error().message(),
            "swap_model.role: 'no-role' is not a role (baseline-convlstm, baseline-vae)")
      << "one role per architecture of the registry";
  EXPECT_EQ(peer().code(swap_model("baseline-vae", "baseline-convlstm", "")), wire::INCOMPATIBLE_MODEL);
  EXPECT_EQ(peer().one(swap_model("my-vae", "baseline-vae", "")).model_swapped().role(), "baseline-vae");

  // SwapModel with trial_id set, "in this order; the first failure is the answer":
  const std::string lstm = queued("lstm-inference");
  // "model names a stored model | NOT_FOUND" (before the trial is looked at)
  EXPECT_EQ(peer().code(swap_model("no-such-model", "", "t999999")), wire::NOT_FOUND);
  // "trial_id names a trial | NOT_FOUND"
  EXPECT_EQ(peer().code(swap_model("baseline-convlstm", "", "t999999")), wire::NOT_FOUND);
  // "the trial has a model (not frontier) | FAILED_PRECONDITION"
  EXPECT_EQ(peer().code(swap_model("baseline-convlstm", "", busy_)), wire::FAILED_PRECONDITION);
  // "the model has the trial's architecture | INCOMPATIBLE_MODEL"
  EXPECT_EQ(peer().code(swap_model("baseline-vae", "", lstm)), wire::INCOMPATIBLE_MODEL);
  // "queued trial: it loads into its own manifest's model (§8) | INCOMPATIBLE_MODEL"
  EXPECT_EQ(peer().code(swap_model(unloadable_, "", lstm)), wire::INCOMPATIBLE_MODEL);
  EXPECT_EQ(peer().one(swap_model("baseline-convlstm", "", lstm)).model_swapped().trial_id(), lstm);
  stop(lstm);
  // "the trial is queued or running (not ended) | FAILED_PRECONDITION"
  EXPECT_EQ(peer().code(swap_model("baseline-convlstm", "", lstm)), wire::FAILED_PRECONDITION);
}

TEST_F(Requests, AnUploadInPiecesAndEveryRefusalOfSection8) {
  const std::string weights = [] {
    const auto w = state().models.weights(state().models.manifest("baseline-convlstm").id);
    return std::string(w.begin(), w.end());
  }();
  const std::string manifest = manifest_json(state(), "baseline-convlstm");
  const std::string sha = sha256_of(weights);

  // UploadModel, "checked in this order":
  EXPECT_EQ(peer().code(upload_model(0, "NOT HEX", "{}")), wire::INVALID_ARGUMENT) << "size first";
  auto a = peer().answers(upload_model(0, "NOT HEX", "{}"));
  EXPECT_EQ(a.at(0).error().message().rfind("upload_model.size: ", 0), 0u) << a.at(0).error().message();
  EXPECT_EQ(peer().code(upload_model((1ull << 30) + 1, sha, manifest)), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(upload_model(10, std::string(64, 'A'), manifest)), wire::INVALID_ARGUMENT) << "lowercase hex only";
  EXPECT_EQ(peer().code(upload_model(10, sha, "not json")), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(upload_model(10, sha, R"({"format_version":1})")), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(upload_model(10, sha, manifest, "Bad Tag")), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(upload_model(10, sha, manifest, "baseline-vae")), wire::INCOMPATIBLE_MODEL);
  // The manifest's architecture: one memory's registry knows (§5.6), checked by the store it is handed to.
  nlohmann::json unknown = nlohmann::json::parse(manifest);
  unknown["architecture"] = "transformer";
  a = peer().answers(upload_model(10, sha, unknown.dump()));
  EXPECT_EQ(a.at(0).error().code(), wire::INVALID_ARGUMENT);
  EXPECT_EQ(a.at(0).error().message(), "upload_model.manifest_json: manifest: architecture 'transformer' is unknown");

  auto open = [&](std::uint64_t size, const std::string& digest) {
    const auto ready = peer().one(upload_model(size, digest, manifest));
    EXPECT_TRUE(ready.has_upload_ready()) << ready.DebugString();
    return ready.upload_ready().upload_id();
  };
  // A good upload in three pieces: "Chunks are not acknowledged"; the last one is answered ModelStored
  // "that chunk's request id".
  const std::uint64_t good = open(weights.size(), sha);
  const std::size_t third = weights.size() / 3;
  EXPECT_TRUE(peer().answers(upload_chunk(20, good, 0, weights.substr(0, third), false)).empty());
  EXPECT_TRUE(peer().answers(upload_chunk(21, good, third, weights.substr(third, third), false)).empty());
  const auto stored = peer().one(upload_chunk(22, good, 2 * third, weights.substr(2 * third), true));
  ASSERT_TRUE(stored.has_model_stored()) << stored.DebugString();
  EXPECT_EQ(stored.request_id(), 22u);
  EXPECT_EQ(stored.model_stored().model().id(), sha);

  // "no such upload open on this connection | NOT_FOUND"
  EXPECT_EQ(peer().code(upload_chunk(23, good, 0, "x", false)), wire::NOT_FOUND) << "completed: closed";
  {
    Peer other(harness_->handler());
    other.hello();
    const std::uint64_t mine = open(weights.size(), sha);
    EXPECT_EQ(other.code(upload_chunk(24, mine, 0, "x", false)), wire::NOT_FOUND) << "another connection's upload";
    // "Any refusal other than NOT_FOUND discards the upload. Chunks already sent behind the refused one are
    // then each answered NOT_FOUND."
    // "offset != bytes received so far | INVALID_ARGUMENT" (a chunk out of order)
    EXPECT_TRUE(peer().answers(upload_chunk(25, mine, 0, weights.substr(0, 100), false)).empty());
    EXPECT_EQ(peer().code(upload_chunk(26, mine, 200, weights.substr(200, 100), false)), wire::INVALID_ARGUMENT);
    EXPECT_EQ(peer().code(upload_chunk(27, mine, 100, weights.substr(100, 100), false)), wire::NOT_FOUND) << "discarded";
  }
  // "more bytes than size | INVALID_ARGUMENT" (an oversize chunk)
  std::uint64_t id = open(10, sha256_of("0123456789"));
  EXPECT_EQ(peer().code(upload_chunk(28, id, 0, "0123456789+", false)), wire::INVALID_ARGUMENT);
  EXPECT_EQ(peer().code(upload_chunk(29, id, 0, "0123456789", true)), wire::NOT_FOUND);
  // "last set with fewer than size bytes | INVALID_ARGUMENT"
  id = open(10, sha256_of("0123456789"));
  EXPECT_EQ(peer().code(upload_chunk(30, id, 0, "01234", true)), wire::INVALID_ARGUMENT);
  // "the bytes do not hash to sha256 | CHECKSUM_MISMATCH"
  id = open(10, sha256_of("0123456789"));
  EXPECT_EQ(peer().code(upload_chunk(31, id, 0, "9876543210", true)), wire::CHECKSUM_MISMATCH);
  // "the weights cannot be loaded into the manifest's model, for any reason ... | INCOMPATIBLE_MODEL"
  id = open(10, sha256_of("0123456789"));
  EXPECT_EQ(peer().code(upload_chunk(32, id, 0, "0123456789", true)), wire::INCOMPATIBLE_MODEL);
  // "fewer than 4 uploads open on this connection | FAILED_PRECONDITION"
  for (int i = 0; i < 4; ++i) open(10, sha);
  EXPECT_EQ(peer().code(upload_model(10, sha, manifest)), wire::FAILED_PRECONDITION);
  EXPECT_EQ(peer().state().uploads.size(), 4u);
  harness_->handler().close(peer().state());  // "An upload is discarded when its connection closes"
  EXPECT_TRUE(peer().state().uploads.empty());
}

// ---- limits ----------------------------------------------------------------------------------------------

TEST(Limits, TheOpenUploadsOfTheWholeServerDeclareAtMostTheSpoolBound) {
  Harness h("spool-bound", [](server::ServerConfig& c, const fs::path&) { c.max_upload_spool_bytes = 3u << 20; });
  const std::string manifest = manifest_json(h.state(), "baseline-convlstm");
  const std::string sha(64, 'a');
  Peer first(h.handler()), second(h.handler());
  first.hello();
  second.hello();
  // §8: "the sizes of all uploads open on the server, this one's included, are at most max_upload_spool_bytes".
  EXPECT_TRUE(first.one(upload_model(2u << 20, sha, manifest)).has_upload_ready());
  const auto over = second.one(upload_model((1u << 20) + 1, sha, manifest));
  EXPECT_EQ(error_of(over),
            "FAILED_PRECONDITION upload_model.size: 1048577 more bytes would take the server's open uploads (2097152 bytes) past "
            "max_upload_spool_bytes (3145728)");
  EXPECT_TRUE(second.one(upload_model(1u << 20, sha, manifest)).has_upload_ready()) << "exactly at the bound";
  EXPECT_EQ(error_of(first.one(upload_model(1, sha, manifest))).rfind("FAILED_PRECONDITION upload_model.size: 1 more bytes", 0), 0u);
  // An upload that ends (here refused at a wrong offset, §8: "any refusal but NOT_FOUND discards the upload")
  // gives its bytes back.
  EXPECT_EQ(first.code(upload_chunk(20, 1, 5, "x", false)), wire::INVALID_ARGUMENT);
  EXPECT_TRUE(second.one(upload_model(2u << 20, sha, manifest)).has_upload_ready());
  EXPECT_EQ(h.state().upload_spool_bytes.load(), 3u << 20);
}

TEST(Trials, AStopThatArrivesAfterTheEndIsRefusedAndTheEndStands) {
  Harness h("stop-after-end", [](server::ServerConfig& c, const fs::path&) { c.workers = 2; });
  Peer p(h.handler());
  p.hello();
  ASSERT_TRUE(p.one(request(2, [](wire::Envelope& e) { e.mutable_subscribe()->add_streams(wire::EVENTS); })).has_subscribed());
  const std::string id = p.one(start_trial("eight_rooms", "frontier", 0.05)).trial_started().trial_id();
  // §6.3 "The End event is sent after the report is stored": wait for it, then stop the trial.
  bool ended = false;
  for (auto deadline = std::chrono::steady_clock::now() + 60s; !ended && std::chrono::steady_clock::now() < deadline;) {
    for (const auto& e : p.ask(status_request())) ended |= e.has_event() && e.event().trial_id() == id && e.event().has_end();
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(ended);
  // §5.3: StopTrial of an ended trial is FAILED_PRECONDITION, never TrialStopping{running}; ListTrials agrees.
  const auto stop = p.one(request(9, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(id); }));
  EXPECT_EQ(error_of(stop), "FAILED_PRECONDITION trial_id: trial " + id + " has already ended (finished)");
  const auto list = p.one(request(10, [](wire::Envelope& e) { e.mutable_list_trials(); }));
  ASSERT_EQ(list.trial_list().trials_size(), 1);
  EXPECT_EQ(list.trial_list().trials(0).state(), "finished");
  EXPECT_TRUE(p.one(request(11, [&](wire::Envelope& e) { e.mutable_get_report()->set_trial_id(id); })).has_report_header());
}

TEST(Trials, ARecordedTrialKeepsItsRecordingAndGetReportSendsIt) {
  Harness h("recording", [](server::ServerConfig& c, const fs::path&) { c.workers = 2; });
  Peer p(h.handler());
  p.hello();
  ASSERT_TRUE(p.one(request(2, [](wire::Envelope& e) { e.mutable_subscribe()->add_streams(wire::EVENTS); })).has_subscribed());
  // §5.2: "record (bool, false): the trial is recorded as an MCAP file"; 0.1 minutes: 6 s of robot time, ticks 0 to 60.
  const std::string recorded = p.one(start_trial("eight_rooms", "frontier", 0.1, "", {{"record", "true"}})).trial_started().trial_id();
  const std::string plain = p.one(start_trial("eight_rooms", "frontier", 0.1)).trial_started().trial_id();
  std::set<std::string> ended;
  for (auto deadline = std::chrono::steady_clock::now() + 60s; ended.size() < 2 && std::chrono::steady_clock::now() < deadline;) {
    for (const auto& e : p.ask(status_request()))
      if (e.has_event() && e.event().has_end()) ended.insert(e.event().trial_id());
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_EQ(ended.size(), 2u);
  const fs::path file = h.state().config.data_dir / "recordings" / (recorded + ".mcap");
  ASSERT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(h.state().config.data_dir / "recordings" / (plain + ".mcap")));

  // §5.3: "recorded (whether it has a recording ...) and recording_bytes (the recording's size ...; 0 without one)".
  const auto list = p.one(request(10, [](wire::Envelope& e) { e.mutable_list_trials(); }));
  ASSERT_EQ(list.trial_list().trials_size(), 2);
  for (const auto& t : list.trial_list().trials()) {
    EXPECT_EQ(t.recorded(), t.trial_id() == recorded) << t.trial_id();
    EXPECT_EQ(t.recording_bytes(), t.trial_id() == recorded ? fs::file_size(file) : 0u) << t.trial_id();
  }

  // §7: "with include_recording, then recording.mcap"; "Check each file's length against size and its SHA-256".
  const auto answers = p.answers(request(11, [&](wire::Envelope& e) {
    e.mutable_get_report()->set_trial_id(recorded);
    e.mutable_get_report()->set_include_files(true);
    e.mutable_get_report()->set_include_recording(true);
  }));
  ASSERT_FALSE(answers.empty());
  ASSERT_TRUE(answers.front().has_report_header()) << answers.front().DebugString();
  std::vector<std::string> names;
  for (const auto& f : answers.front().report_header().files()) names.push_back(f.name());
  EXPECT_EQ(names, (std::vector<std::string>{"report.json", "map.png", "map.pgm", "map.yaml", "recording.mcap"}));
  const auto& announced = answers.front().report_header().files(4);
  std::string bytes;
  for (const auto& a : answers)
    if (a.has_file_chunk() && a.file_chunk().name() == "recording.mcap") {
      EXPECT_EQ(a.file_chunk().offset(), bytes.size());
      bytes += a.file_chunk().data();
    }
  EXPECT_EQ(bytes.size(), announced.size());
  EXPECT_EQ(sha256_of(bytes), announced.sha256());
  std::ifstream in(file, std::ios::binary);
  EXPECT_EQ(bytes, std::string(std::istreambuf_iterator<char>(in), {}));
  const mcap::Reader reader(file.string());
  EXPECT_TRUE(reader.indexed());
  std::map<std::string, std::uint64_t> counts;
  for (const auto& [id, channel] : reader.channels())
    counts[channel.topic] = reader.statistics().channel_message_counts.count(id) ? reader.statistics().channel_message_counts.at(id) : 0;
  // §5.2: "/scan (..., 5 Hz), /odom ... at each tick", "none for frontier, whose robot is blind".
  EXPECT_EQ(counts.at("/odom"), 61u);
  EXPECT_EQ(counts.at("/scan"), 31u);
  EXPECT_EQ(counts.at("/camera/image_raw"), 0u);

  // §7: "so has include_recording for a trial that was not recorded" (FAILED_PRECONDITION, the message).
  const auto refused = p.one(request(12, [&](wire::Envelope& e) {
    e.mutable_get_report()->set_trial_id(plain);
    e.mutable_get_report()->set_include_recording(true);
  }));
  EXPECT_EQ(error_of(refused),
            "FAILED_PRECONDITION get_report.include_recording: trial " + plain + " was not recorded (the setting record was false)");
}

TEST(Limits, AnAnswerTooLargeForAFrameIsRefusedUnderItsIdAndTheConnectionGoesOn) {
  Harness h("limits", [](server::ServerConfig& c, const fs::path&) {
    c.max_frame_bytes = 4096;
    c.chunk_bytes = 1024;
  });
  Peer p(h.handler());
  p.hello();
  // ListModels lists every model with its tags: more than 4 KiB with these.
  for (int i = 0; i < 50; ++i) h.state().models.tag("baseline-vae", "tag-" + std::to_string(i) + "-" + std::string(50, 'x'));
  const auto a = p.answers(request(42, [](wire::Envelope& e) { e.mutable_list_models(); }));
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].error().code(), wire::FRAME_TOO_LARGE);
  EXPECT_EQ(a[0].request_id(), 42u);
  // A message quoting a value as long as a frame is cut, so that the Error itself fits one.
  const std::string huge(100000, 'x');
  const auto b = p.answers(request(43, [&](wire::Envelope& e) { e.mutable_stop_trial()->set_trial_id(huge); }));
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].error().code(), wire::NOT_FOUND);
  EXPECT_LE(b[0].error().message().size(), server::RequestHandler::kMaxErrorMessageBytes + 3);
  const auto c = p.answers(request(44, [](wire::Envelope& e) { e.mutable_list_trials()->set_limit(1); }));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_TRUE(c[0].has_trial_list()) << "the connection goes on; " << c[0].DebugString();
}

// ---- fuzz --------------------------------------------------------------------------------------------------

namespace {

/// The codes PROTOCOL.md lets each request be refused with (§5's table and §3), beside those any request may
/// get (FRAME_TOO_LARGE; UNAUTHENTICATED and HELLO_REQUIRED are checked apart).
std::set<wire::ErrorCode> documented(B body) {
  using E = std::set<wire::ErrorCode>;
  switch (body) {
    case B::kHello:
      return E{wire::VERSION_MISMATCH, wire::HELLO_REQUIRED};
    case B::kStatusRequest:
      return E{};
    case B::kStartTrial:
      return E{wire::NOT_FOUND, wire::INVALID_ARGUMENT, wire::INCOMPATIBLE_MODEL, wire::FAILED_PRECONDITION, wire::QUEUE_FULL, wire::SHUTTING_DOWN};
    case B::kStopTrial:
      return E{wire::NOT_FOUND, wire::FAILED_PRECONDITION};
    case B::kListTrials:
      return E{wire::INVALID_ARGUMENT};  // a limit above 100 000
    case B::kSubscribe:
      return E{wire::INVALID_ARGUMENT, wire::NOT_FOUND};
    case B::kUnsubscribe:
      return E{wire::NOT_FOUND};
    case B::kGetReport:
      return E{wire::NOT_FOUND, wire::FAILED_PRECONDITION};
    case B::kListModels:
      return E{};
    case B::kUploadModel:
      return E{wire::INVALID_ARGUMENT, wire::INCOMPATIBLE_MODEL, wire::FAILED_PRECONDITION};
    case B::kUploadChunk:
      return E{wire::NOT_FOUND, wire::INVALID_ARGUMENT, wire::CHECKSUM_MISMATCH, wire::INCOMPATIBLE_MODEL};
    case B::kDownloadModel:
      return E{wire::NOT_FOUND};
    case B::kTagModel:
      return E{wire::NOT_FOUND, wire::INVALID_ARGUMENT, wire::INCOMPATIBLE_MODEL};
    case B::kSwapModel:
      return E{wire::NOT_FOUND, wire::INVALID_ARGUMENT, wire::INCOMPATIBLE_MODEL, wire::FAILED_PRECONDITION};
    // §5.7's table
    case B::kCreateMemory:
      return E{wire::INVALID_ARGUMENT, wire::ALREADY_EXISTS, wire::NOT_FOUND};
    case B::kListMemories:
      return E{};
    case B::kGetMemoryHistory:
      return E{wire::NOT_FOUND};
    case B::kSnapshotMemory:
      return E{wire::NOT_FOUND, wire::INVALID_ARGUMENT};
    case B::kResetMemory:
      return E{wire::NOT_FOUND, wire::FAILED_PRECONDITION, wire::INCOMPATIBLE_MODEL};
    case B::kDeleteMemory:
      return E{wire::NOT_FOUND, wire::FAILED_PRECONDITION};
    default:
      return E{wire::UNKNOWN_MESSAGE};  // no body, or one only a server sends
  }
}

/// Random requests from a fixed seed, drawn from values near the edges of what the manual allows.
class Fuzzer {
 public:
  Fuzzer(std::uint64_t seed, std::string manifest, std::string model_prefix) : rng_(seed), manifest_(std::move(manifest)) {
    strings_ = {"",
                "eight_rooms",
                "eight_rooms_empty",
                "noisy_tv",
                "atlantis",
                "frontier",
                "vae",
                "lstm-inference",
                "lstm-learning",
                "baseline-convlstm",
                "baseline-vae",
                "mine",
                "t000001",
                "t000002",
                "t000003",
                "t999999",
                model_prefix,
                "Bad Tag",
                std::string(70, 'a'),
                "\xc3\xa9t\xc3\xa9",
                std::string(3000, 'z'),
                "../../etc/passwd"};
  }

  wire::Envelope envelope() {
    wire::Envelope e;
    e.set_request_id(pick<std::uint64_t>({0, 1, 2, 7, 1000, std::numeric_limits<std::uint64_t>::max()}));
    // Every body of the oneof (a client's requests more often), or none.
    static const std::vector<int> bodies = {10, 10, 11, 12, 20, 21, 30, 30, 30, 31, 32, 32, 33, 34, 35, 40, 40, 41, 42, 42,
                                            43, 44, 50, 50, 51, 52, 60, 61, 62, 62, 62, 63, 64, 64, 64, 64, 65, 66, 66, 67,
                                            68, 68, 69, 70, 70, 70, 71, 80, 80, 81, 82, 84, 86, 88, 88, 90, 91, 0};
    const int field = bodies[index(bodies.size())];
    if (field == 0) return e;
    const auto* d = wire::Envelope::descriptor()->FindFieldByNumber(field);
    google::protobuf::Message* body = e.GetReflection()->MutableMessage(&e, d);
    switch (field) {
      case 10:
        for (int n = int(index(3)); n > 0; --n) e.mutable_hello()->add_versions(wire::ProtocolVersion(pick<int>({0, 1, 1, 2, 99})));
        e.mutable_hello()->set_token(pick<std::string>({"", "s3cret", "wrong"}));
        break;
      case 30: {
        auto* s = e.mutable_start_trial();
        s->set_world(pick<std::string>({"eight_rooms", "eight_rooms_empty", "noisy_tv", "atlantis", ""}));
        s->set_condition(pick<std::string>({"frontier", "frontier", "vae", "lstm-inference", "lstm-learning", "telepathy", ""}));
        s->set_seed(rng_());
        s->set_minutes(number());
        s->set_model(text());
        s->set_memory(pick<std::string>({"", "", "", "lab", "nowhere"}));
        static const std::vector<std::string> names = {"tick_hz",
                                                       "curiosity.mode",
                                                       "memory.ssim.mode",
                                                       "memory.score_every_ticks",
                                                       "colour",
                                                       "exploration.frontier.gain_scale",
                                                       "curiosity.ssim_threshold",
                                                       ""};
        static const std::vector<std::string> values = {"0", "1", "10", "-1", "2", "x", "nan", "1e400", "paper", "gaussian", "true", ""};
        for (int n = int(index(3)); n > 0; --n) (*s->mutable_options())[names[index(names.size())]] = values[index(values.size())];
        break;
      }
      case 32:
        e.mutable_stop_trial()->set_trial_id(text());
        break;
      case 34:
        e.mutable_list_trials()->set_limit(pick<std::uint32_t>({0, 1, 5, 100000, std::numeric_limits<std::uint32_t>::max()}));
        break;
      case 40: {
        auto* s = e.mutable_subscribe();
        s->set_trial_id(pick<std::string>({"", "", "t000001", "t999999", text()}));
        for (int n = int(index(3)); n > 0; --n) s->add_streams(wire::Stream(pick<int>({0, 1, 2, 3, 4, 5, 6, -1, 1000})));
        s->set_map_period_s(number());
        break;
      }
      case 42:
        e.mutable_unsubscribe()->set_subscription_id(pick<std::uint64_t>({0, 1, 2, 3, 4, 1u << 20}));
        break;
      case 50:
        e.mutable_get_report()->set_trial_id(text());
        e.mutable_get_report()->set_include_files(index(2) == 0);
        break;
      case 62: {
        auto* u = e.mutable_upload_model();
        u->set_size(pick<std::uint64_t>({0, 1, 10, 1000, 1ull << 30, (1ull << 30) + 1, std::numeric_limits<std::uint64_t>::max()}));
        u->set_sha256(
            pick<std::string>({std::string(64, 'a'), std::string(64, 'A'), std::string(63, '0'), model_store::sha256_hex("0123456789", 10), ""}));
        u->set_manifest_json(pick<std::string>({manifest_, manifest_, "{}", "[]", "null", "not json", R"({"format_version":2})", ""}));
        u->set_tag(pick<std::string>({"", "", "mine", "baseline-vae", "baseline-convlstm", "Bad Tag", std::string(65, 'a')}));
        break;
      }
      case 64: {
        auto* c = e.mutable_upload_chunk();
        c->set_upload_id(pick<std::uint64_t>({0, 1, 2, 3, 4, 5, 6, 1000}));
        c->set_offset(pick<std::uint64_t>({0, 0, 1, 5, 10, 1000, std::numeric_limits<std::uint64_t>::max()}));
        c->set_data(pick<std::string>({"", "0123456789", "01234", "x", std::string(2000, 'y')}));
        c->set_last(index(3) == 0);
        break;
      }
      case 66:
        e.mutable_download_model()->set_model(pick<std::string>({"baseline-convlstm", "mine", "nothing", text()}));
        break;
      case 68:
        e.mutable_tag_model()->set_model(text());
        e.mutable_tag_model()->set_tag(text());
        break;
      case 70:
        e.mutable_swap_model()->set_model(text());
        e.mutable_swap_model()->set_role(pick<std::string>({"", "baseline-vae", "baseline-convlstm", "no-role"}));
        e.mutable_swap_model()->set_trial_id(pick<std::string>({"", "", "t000001", "t000002", "t000003", "t999999"}));
        break;
      case 80:
        e.mutable_create_memory()->set_name(pick<std::string>({"lab", "lab", "Bad Name", std::string(65, 'a'), ""}));
        e.mutable_create_memory()->set_from(pick<std::string>({"baseline-convlstm", "baseline-vae", "nothing", ""}));
        break;
      case 84:
        e.mutable_get_memory_history()->set_name(pick<std::string>({"lab", "nowhere", text()}));
        break;
      case 86:
        e.mutable_snapshot_memory()->set_name(pick<std::string>({"lab", "nowhere"}));
        e.mutable_snapshot_memory()->set_tag(pick<std::string>({"day1", "baseline-vae", "Bad Tag", ""}));
        break;
      case 88:
        e.mutable_reset_memory()->set_name(pick<std::string>({"lab", "nowhere"}));
        e.mutable_reset_memory()->set_to(pick<std::string>({"1", "v1", "v9", "baseline-convlstm", "baseline-vae", text()}));
        break;
      case 90:
        e.mutable_delete_memory()->set_name(pick<std::string>({"lab", "nowhere", ""}));
        break;
      default:
        (void)body;  // a server-only body (or ListMemories, which has no fields), left empty
        break;
    }
    return e;
  }

  /// An envelope's bytes, mutated: bits flipped, bytes inserted or removed, cut short.
  std::string mutated(const wire::Envelope& e) {
    std::string bytes = e.SerializeAsString();
    for (int n = 1 + int(index(4)); n > 0; --n) {
      const std::size_t at = bytes.empty() ? 0 : index(bytes.size());
      switch (index(4)) {
        case 0:
          if (!bytes.empty()) bytes[at] = char(bytes[at] ^ (1 << index(8)));
          break;
        case 1:
          bytes.insert(bytes.begin() + std::ptrdiff_t(at), char(rng_()));
          break;
        case 2:
          if (!bytes.empty()) bytes.erase(at, 1);
          break;
        default:
          bytes.resize(at);
          break;
      }
    }
    return bytes;
  }

  std::size_t index(std::size_t n) { return std::size_t(rng_() % n); }

 private:
  template <typename T>
  T pick(std::vector<T> values) {
    return values[index(values.size())];
  }
  std::string text() { return strings_[index(strings_.size())]; }
  double number() {
    return pick<double>({0.0, -1.0, 1e-300, 0.001, 0.01, 0.1, 0.2, 1.0, 2.0, 12.0, 1441.0, 1e300, std::nan(""),
                         std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()});
  }

  std::mt19937_64 rng_;
  std::string manifest_;
  std::vector<std::string> strings_;
};

}  // namespace

TEST(Fuzz, TwoThousandRandomAndMutatedRequestsAreAnsweredWithDocumentedCodes) {
  Harness h("fuzz", [](server::ServerConfig& c, const fs::path& dir) {
    std::ofstream(dir / "token") << "s3cret\n";
    fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);
    c.token_file = dir / "token";
    c.subscriber_queue = 64;
  });
  Fuzzer fuzz(20261215, manifest_json(h.state(), "baseline-convlstm"), h.state().models.manifest("baseline-convlstm").id.substr(0, 8));
  // Three connections: one with the token, one without, one renewed now and then (it starts before Hello).
  std::vector<std::unique_ptr<Peer>> peers;
  peers.push_back(std::make_unique<Peer>(h.handler()));
  peers.push_back(std::make_unique<Peer>(h.handler()));
  peers.push_back(std::make_unique<Peer>(h.handler()));
  EXPECT_TRUE(peers[0]->hello("s3cret").authenticated());
  EXPECT_FALSE(peers[1]->hello("wrong").authenticated());

  constexpr int kIterations = 2000;
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  int done = 0, refused = 0, answered = 0, mutated = 0;
  std::map<wire::ErrorCode, int> codes;
  for (; done < kIterations && std::chrono::steady_clock::now() < deadline; ++done) {
    const std::size_t which = fuzz.index(3);
    if (which == 2 && fuzz.index(20) == 0) peers[2] = std::make_unique<Peer>(h.handler());
    Peer& p = *peers[which];
    const bool hello_done = p.state().hello_done, authenticated = p.state().authenticated;
    wire::Envelope request = fuzz.envelope();
    std::vector<wire::Envelope> out;
    if (fuzz.index(4) == 0) {  // bytes rather than an Envelope
      ++mutated;
      const std::string bytes = fuzz.mutated(request);
      out = p.feed(bytes);
      try {
        request = proto::decode_envelope(bytes);
      } catch (const proto::FrameError&) {
        std::erase_if(out, [](const wire::Envelope& e) { return e.has_event(); });  // telemetry of this connection's subscriptions
        ASSERT_EQ(out.size(), 1u) << "iteration " << done;
        EXPECT_EQ(out[0].error().code(), wire::NOT_AN_ENVELOPE) << "iteration " << done;
        EXPECT_EQ(out[0].request_id(), 0u);
        ++refused;
        continue;
      }
    } else {
      out = p.ask(request);
    }
    const B body = request.body_case();
    const std::string what = "iteration " + std::to_string(done) + ": " + request.ShortDebugString().substr(0, 300);
    std::vector<wire::Envelope> answers;
    for (auto& e : out)
      if (!e.has_event()) answers.push_back(std::move(e));
    if (body != B::kUploadChunk) {
      ASSERT_FALSE(answers.empty()) << "every request but UploadChunk is answered; " << what;
    }
    for (std::size_t i = 0; i < answers.size(); ++i) {
      EXPECT_EQ(answers[i].request_id(), request.request_id()) << what;
      if (!answers[i].has_error()) continue;
      EXPECT_EQ(i + 1, answers.size()) << "an Error is always the last message for its request id; " << what;
      const wire::ErrorCode code = answers[i].error().code();
      ++codes[code];
      const bool needs_hello = !hello_done && body != B::kHello && documented(body) != std::set<wire::ErrorCode>{wire::UNKNOWN_MESSAGE};
      const server::Access access = manual_access(body);
      if (needs_hello) {
        EXPECT_EQ(code, wire::HELLO_REQUIRED) << what;
      } else if (hello_done && !authenticated && access == server::Access::mutating) {
        EXPECT_EQ(code, wire::UNAUTHENTICATED) << what;
      } else {
        EXPECT_TRUE(documented(body).count(code) || code == wire::FRAME_TOO_LARGE)
            << wire::ErrorCode_Name(code) << " is not documented for this request: " << answers[i].error().message() << "; " << what;
      }
      EXPECT_FALSE(answers[i].error().message().empty()) << what;
    }
    const wire::ErrorCode last = !answers.empty() && answers.back().has_error() ? answers.back().error().code() : wire::ERROR_CODE_UNSPECIFIED;
    if (!hello_done && body != B::kHello && documented(body) != std::set<wire::ErrorCode>{wire::UNKNOWN_MESSAGE}) {
      EXPECT_TRUE(answers.size() == 1 && last == wire::HELLO_REQUIRED) << "before Hello; " << what;
    } else if (hello_done && !authenticated && manual_access(body) == server::Access::mutating) {
      EXPECT_TRUE(answers.size() == 1 && last == wire::UNAUTHENTICATED) << "without the token; " << what;
    }
    if (last != wire::ERROR_CODE_UNSPECIFIED)
      ++refused;
    else
      ++answered;
    if (p.state().close_after_answers) peers[which] = std::make_unique<Peer>(h.handler());  // the session would close it
  }
  EXPECT_EQ(done, kIterations) << "the loop ran out of time";
  std::string summary;
  for (const auto& [code, n] : codes) summary += " " + wire::ErrorCode_Name(code) + "=" + std::to_string(n);
  std::printf("fuzz: %d requests (%d as mutated bytes): %d answered, %d refused:%s\n", done, mutated, answered, refused, summary.c_str());
  EXPECT_EQ(codes.count(wire::INTERNAL), 0u) << "no input is a server fault";
  EXPECT_GT(answered, 100) << "the fuzz reaches past the refusals";
}

// ---- issue 33: what a newcomer met (the token's refusal, one server per data directory, a crashed trial's
// recording, world files of the server's own) ------------------------------------------------------------

namespace {

/// A token file "s3cret" in `dir`, private, as the server's.
void give_token(server::ServerConfig& c, const fs::path& dir) {
  std::ofstream(dir / "token") << "s3cret\n";
  fs::permissions(dir / "token", fs::perms::owner_read | fs::perms::owner_write);
  c.token_file = dir / "token";
}

}  // namespace

TEST(Auth, ARefusalSaysWhetherNoTokenOrAWrongOneWasGivenAndNamesTokenFile) {
  // It read "start_trial: needs the server's token (give it in Hello)" for both, in the protocol's words.
  Harness h("auth-words", give_token);
  Peer anonymous(h.handler()), wrong(h.handler());
  anonymous.hello();
  wrong.hello("s3cre");
  // §4: "The message names the request and says which case it is, with the way out, the clients' --token-file"
  EXPECT_EQ(error_of(anonymous.one(start_trial("eight_rooms", "frontier", 0.1))),
            "UNAUTHENTICATED start_trial: needs the server's token, and no token was given: give the server's token file with --token-file FILE");
  EXPECT_EQ(error_of(wrong.one(start_trial("eight_rooms", "frontier", 0.1))),
            "UNAUTHENTICATED start_trial: needs the server's token, and the token given is wrong: check the file given with --token-file (its "
            "first line must be the server's token)");
  EXPECT_EQ(error_of(anonymous.one(request(5, [](wire::Envelope& e) { e.mutable_tag_model()->set_model("baseline-vae"); }))),
            "UNAUTHENTICATED tag_model: needs the server's token, and no token was given: give the server's token file with --token-file FILE")
      << "named by the request refused";
}

TEST(DataDir, ASecondServerOnTheSameDataDirectoryIsRefusedNamingItsPidAndTouchesNothing) {
  const fs::path dir = test_support::temporary_dir("data-lock");
  server::ServerConfig c;
  c.data_dir = dir / "data";
  c.workers = 1;
  std::string running;
  {
    auto first = std::make_unique<server::ServerState>(c);
    server::RequestHandler handler(*first);
    Peer p(handler);
    p.hello();
    running = p.one(start_trial("eight_rooms", "frontier", 600)).trial_started().trial_id();
    for (int i = 0; i < 2000 && first->trials.get(running)->state != "running"; ++i) std::this_thread::sleep_for(5ms);
    ASSERT_EQ(first->trials.get(running)->state, "running");
    // Before the lock, a second server opened the same trials.sqlite and marked this running trial interrupted.
    try {
      server::ServerState second(c);
      ADD_FAILURE() << "a second server opened the data directory";
    } catch (const server::DataDirInUse& e) {
      EXPECT_EQ(std::string(e.what()), "data: '" + c.data_dir.string() + "' is in use by another vemx-server (PID " + std::to_string(::getpid()) +
                                           "); stop that server first, or give this one another --data");
    }
    EXPECT_EQ(first->trials.get(running)->state, "running") << "the refused server marked nothing";
  }
  // The first is gone: the lock with it (the file stays, and holds no lock).
  EXPECT_TRUE(fs::exists(c.data_dir / "vemx-server.lock"));
  EXPECT_NO_THROW(server::ServerState again(c));
  fs::remove_all(dir);
}

namespace {

wire::Envelope get_report(const std::string& trial_id, bool include_files, bool include_recording) {
  return request(11, [&](wire::Envelope& e) {
    e.mutable_get_report()->set_trial_id(trial_id);
    e.mutable_get_report()->set_include_files(include_files);
    e.mutable_get_report()->set_include_recording(include_recording);
  });
}

}  // namespace

TEST(Trials, ATrialACrashCutShortHasNoReportButItsRecordingIsServed) {
  // What a kill -9 leaves: the trial's row still running, its recording cut mid-chunk. (The whole crash, with a
  // real server and SIGKILL, is tests/server/server_cli_test.sh's.)
  const fs::path dir = test_support::temporary_dir("crash-recording");
  std::string id, bytes;
  {
    server::TrialStore store(dir / "data");
    server::TrialRecord r;
    r.state = "running";
    r.world = "eight_rooms";
    r.condition = "frontier";
    r.seed = 7;
    r.minutes = 600;
    r.options_json = R"({"record":"true"})";
    r.created_utc = "2026-12-24T23:00:00Z";
    r.sim_time_s = 42.5;
    id = store.insert(r);
    fs::create_directories(dir / "data" / "recordings");
    std::mt19937 random(3);
    for (int i = 0; i < 5000; ++i) bytes += char(random());
    std::ofstream(store.recording_path(id), std::ios::binary) << bytes;
  }
  Harness h(
      "crash-recording", [](server::ServerConfig& c, const fs::path&) { c.chunk_bytes = 1024; }, false, /*reuse=*/true);
  Peer p(h.handler());
  p.hello();
  // §7: without include_recording there is nothing to send, and the refusal says what is there.
  EXPECT_EQ(error_of(p.one(get_report(id, true, false))), "FAILED_PRECONDITION get_report.trial_id: trial " + id +
                                                              " has no report (interrupted); its recording is kept: ask with include_recording "
                                                              "(vemx report " +
                                                              id + " --mcap FILE)");
  // §7: "a trial with no report (interrupted by a crash, failed) that was recorded: ... the header, then the
  // recording alone" (with include_files too: there is no report.json or map.png to send).
  for (const bool include_files : {false, true}) {
    const auto answers = p.answers(get_report(id, include_files, true));
    ASSERT_FALSE(answers.empty());
    ASSERT_TRUE(answers.front().has_report_header()) << answers.front().DebugString();
    const wire::ReportHeader& header = answers.front().report_header();
    EXPECT_EQ(header.trial().state(), "interrupted");
    EXPECT_EQ(header.trial().error(), "the server stopped while it ran");
    EXPECT_EQ(header.sim_time_s(), 42.5) << "its progress as stored";
    EXPECT_EQ(header.report_json(), "");
    ASSERT_EQ(header.files_size(), 1);
    EXPECT_EQ(header.files(0).name(), "recording.mcap");
    EXPECT_EQ(header.files(0).size(), bytes.size());
    EXPECT_EQ(header.files(0).sha256(), sha256_of(bytes));
    std::string got;
    int chunks = 0;
    for (const auto& a : answers) {
      ASSERT_FALSE(a.has_error()) << a.DebugString();
      if (!a.has_file_chunk()) continue;
      EXPECT_EQ(a.file_chunk().name(), "recording.mcap");
      EXPECT_EQ(a.file_chunk().offset(), got.size());
      EXPECT_EQ(a.file_chunk().last(), got.size() + a.file_chunk().data().size() == bytes.size());
      got += a.file_chunk().data();
      ++chunks;
    }
    EXPECT_EQ(got, bytes) << "the bytes the server kept, as they are";
    EXPECT_EQ(chunks, 5);
  }
}

namespace {

/// Waits (60 s at most) for the End event of trial `id` on `p`'s subscription: whether it came.
bool wait_for_end(Peer& p, const std::string& id) {
  for (auto deadline = std::chrono::steady_clock::now() + 60s; std::chrono::steady_clock::now() < deadline;) {
    for (const auto& e : p.ask(status_request()))
      if (e.has_event() && e.event().trial_id() == id && e.event().has_end()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

/// A worlds folder beside the data directory with `files` (name -> text) in it.
auto worlds_folder(std::map<std::string, std::string> files) {
  return [files](server::ServerConfig& c, const fs::path& dir) {
    c.worlds_dir = dir / "worlds";
    fs::create_directories(c.worlds_dir);
    for (const auto& [name, text] : files) std::ofstream(c.worlds_dir / name) << text;
  };
}

/// The folder a Harness named `name` keeps its files in.
fs::path harness_dir(const std::string& name) { return fs::temp_directory_path() / ("vemx-handler-test-" + name + "-" + std::to_string(::getpid())); }

/// What starting a server with `tweak` throws, as its message ("started" when it starts).
std::string refusal_to_start(const std::string& name, const std::function<void(server::ServerConfig&, const fs::path&)>& tweak) {
  std::string message = "started";
  try {
    Harness h(name, tweak);
  } catch (const server::ConfigError& e) {
    message = e.what();
  }
  fs::remove_all(harness_dir(name));
  return message;
}

}  // namespace

TEST(Worlds, AWorldFileInTheServersWorldsFolderIsListedByNameAndTrialsRunInIt) {
  // README: "--world takes a shipped world's name ... or the path of a world file", yet through the server a
  // world of one's own was NOT_FOUND. The server's worlds folder (worlds_dir, DATA/worlds by default) holds them.
  std::vector<std::string> shipped;
  {
    Harness plain("worlds-plain");
    Peer p(plain.handler());
    p.hello();
    const wire::Envelope status = p.one(status_request());
    shipped.assign(status.status().worlds().begin(), status.status().worlds().end());
    EXPECT_TRUE(fs::is_directory(plain.state().config.data_dir / "worlds")) << "the default folder is made, for one to find";
  }
  Harness h("worlds", worlds_folder({{"square_room.yaml", test::square_room_yaml()}, {"notes.txt", "not a world"}}));
  Peer p(h.handler());
  p.hello();
  ASSERT_TRUE(p.one(request(2, [](wire::Envelope& e) { e.mutable_subscribe()->add_streams(wire::EVENTS); })).has_subscribed());
  // §5.1: "worlds (the shipped world names, then those of the server's worlds folder)".
  const wire::Envelope status = p.one(status_request());
  const std::vector<std::string> listed(status.status().worlds().begin(), status.status().worlds().end());
  std::vector<std::string> expected = shipped;
  expected.push_back("square_room");
  EXPECT_EQ(listed, expected);
  const std::string id = p.one(start_trial("square_room", "frontier", 0.05)).trial_started().trial_id();
  ASSERT_TRUE(wait_for_end(p, id));
  const auto header = p.one(get_report(id, false, false));
  ASSERT_TRUE(header.has_report_header()) << error_of(header);
  EXPECT_EQ(header.report_header().trial().world(), "square_room");
  EXPECT_EQ(header.report_header().trial().state(), "finished");
  const nlohmann::json report = nlohmann::json::parse(header.report_header().report_json());
  EXPECT_EQ(report["summary"]["world"], "square_room");
  EXPECT_EQ(report["rooms_source"], "world square_room");
  // §5.2 step 1: a path is not read; the refusal says where a world file goes, and which name it may have.
  std::string known;
  for (const auto& w : shipped) known += (known.empty() ? "" : ", ") + w;
  known += "; in the server's worlds folder: square_room";
  EXPECT_EQ(error_of(p.one(start_trial("/home/me/square_room.yaml", "frontier", 0.05))),
            "NOT_FOUND world: no world '/home/me/square_room.yaml' (shipped: " + known +
                "). The server does not read a client's files: put the world file in the server's worlds folder (worlds_dir; DATA/worlds by "
                "default) as NAME.yaml, restart the server, and give its NAME (the folder has a world 'square_room': if it is this file, give "
                "that name)");
  EXPECT_EQ(error_of(p.one(start_trial("atlantis", "frontier", 0.05))), "NOT_FOUND world: no world 'atlantis' (shipped: " + known + ")");
  EXPECT_EQ(error_of(p.one(start_trial("square_rom", "frontier", 0.05))),
            "NOT_FOUND world: no world 'square_rom'; did you mean square_room? (shipped: " + known + ")")
      << "the nearest name, the folder's included";
}

TEST(Worlds, AWorldFileTheServerCannotTakeStopsItsStartWithFileAndLine) {
  std::string bad = test::square_room_yaml();
  bad.replace(bad.find("floor_surface: floor"), 20, "floor_surface: carpet");
  // "refused with FILE:LINE: reason", as vemx-sim and vemx-explore refuse the same file.
  EXPECT_EQ(
      refusal_to_start("worlds-bad", worlds_folder({{"square_room.yaml", bad}})),
      "worlds_dir: " + (harness_dir("worlds-bad") / "worlds" / "square_room.yaml").string() + ":2: field 'floor_surface': unknown surface 'carpet'");
  EXPECT_EQ(refusal_to_start("worlds-named", worlds_folder({{"lab.yaml", test::square_room_yaml()}})),
            "worlds_dir: " + (harness_dir("worlds-named") / "worlds" / "lab.yaml").string() +
                ":1: name: 'square_room' is not the file's name 'lab' (a world of the worlds folder is named by its file: make them the same)");
  const std::string shadowing = refusal_to_start("worlds-shipped", worlds_folder({{"eight_rooms.yaml", test::square_room_yaml()}}));
  EXPECT_EQ(shadowing.rfind("worlds_dir: " + (harness_dir("worlds-shipped") / "worlds" / "eight_rooms.yaml").string() +
                                ": 'eight_rooms' is a shipped world's name (shipped: eight_rooms, ",
                            0),
            0u)
      << shadowing;
  EXPECT_EQ(refusal_to_start("worlds-ok", worlds_folder({{"square_room.yaml", test::square_room_yaml()}})), "started");
  const fs::path missing = fs::temp_directory_path() / "vemx-no-such-worlds-folder";
  EXPECT_EQ(refusal_to_start("worlds-missing", [&](server::ServerConfig& c, const fs::path&) { c.worlds_dir = missing; }),
            "worlds_dir: '" + missing.string() + "' is not a folder (give an existing folder of world files, NAME.yaml each)");
}
