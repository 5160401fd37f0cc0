#pragma once
// Wall-clock time as vemx's records write it.

#include <string>

namespace vemx {

/// Now, in UTC, as ISO 8601 to the second: "2026-12-25T07:10:00Z" (the trial store's, the model store's and
/// an experiment's timestamps).
std::string utc_now();

}  // namespace vemx
