#pragma once
// The benchmarks' percentile: the sample nearest to rank p * (n - 1), of a copy sorted; 0 for no samples.
#include <algorithm>
#include <cstddef>
#include <vector>

namespace vemx::bench {

inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size() - 1) + 0.5))];
}

}  // namespace vemx::bench
