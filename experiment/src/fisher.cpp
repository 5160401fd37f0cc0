#include "vemx/experiment/fisher.hpp"

#include <boost/math/distributions/hypergeometric.hpp>

#include <algorithm>
#include <stdexcept>

namespace vemx::experiment {

double fisher_exact_two_sided(int a, int b, int c, int d) {
  if (a < 0 || b < 0 || c < 0 || d < 0) throw std::invalid_argument("fisher: counts must not be negative");
  const unsigned row1 = unsigned(a + b), column1 = unsigned(a + c), total = unsigned(a + b + c + d);
  if (total == 0) return 1.0;
  // X = the top-left cell: `column1` draws from `total` items of which `row1` are successes.
  const boost::math::hypergeometric_distribution<double> h(row1, column1, total);
  const unsigned lo = column1 + row1 > total ? column1 + row1 - total : 0, hi = std::min(row1, column1);
  const double observed = boost::math::pdf(h, unsigned(a));
  double p = 0.0;
  for (unsigned k = lo; k <= hi; ++k) {
    const double pk = boost::math::pdf(h, k);
    if (pk <= observed * (1.0 + 1e-7)) p += pk;  // the same tolerance R's fisher.test uses
  }
  return std::min(1.0, p);
}

}  // namespace vemx::experiment
