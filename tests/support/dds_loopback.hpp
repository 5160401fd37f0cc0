#pragma once
// Cyclone DDS confined to loopback for tests: the `lo` interface, no multicast, the one peer 127.0.0.1.
// Each test picks a DDS domain of its own so that tests running at once never hear each other.

#include <cstdlib>
#include <string>

namespace vemx::test {

inline constexpr const char* kLoopbackDdsConfig =
    "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>"
    "</Domain></CycloneDDS>";

/// Sets CYCLONEDDS_URI for this process (and the processes it starts) before any participant exists.
inline void use_loopback_dds() { ::setenv("CYCLONEDDS_URI", kLoopbackDdsConfig, 1); }

}  // namespace vemx::test
