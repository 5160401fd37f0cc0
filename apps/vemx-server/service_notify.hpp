#pragma once
// The service manager's readiness protocol (sd_notify(3), systemd's Type=notify), without libsystemd: one
// datagram to the socket systemd names in $NOTIFY_SOCKET. The Debian package's unit waits for READY=1, so
// `systemctl start vemx-server` returns once the port listens, and a failed start is a failed unit.

#include <string>

namespace vemx {

/// Sends `state` (newline-separated assignments: "READY=1\nSTATUS=listening on ...", "STOPPING=1") to the
/// service manager when $NOTIFY_SOCKET names one (a path, or "@name" in the abstract namespace); does nothing
/// otherwise. Returns whether the datagram was sent.
bool notify_service_manager(const std::string& state);

}  // namespace vemx
