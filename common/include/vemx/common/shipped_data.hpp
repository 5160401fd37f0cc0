#pragma once
// Where the read-only data vemx ships with its executables is: installed (`cmake --install`, the Debian
// package) it is PREFIX/share/vemx beside PREFIX/bin; in a build tree it is the source tree the build was
// made from. Asked at run time, so that an installed tree needs nothing of the build or source tree and can
// be moved (`cmake --install build --prefix DIR`).

#include <filesystem>
#include <string>

namespace vemx {

/// The shipped file or folder `name` ("models", "plot_experiment.py"): PREFIX/share/vemx/NAME when the running
/// executable is PREFIX/bin/PROGRAM and that exists, else `in_source_tree` (its place in the source tree).
std::filesystem::path shipped_data(const std::string& name, const std::filesystem::path& in_source_tree);

}  // namespace vemx
