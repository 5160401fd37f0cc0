#pragma once
// Fisher's exact test of a 2 x 2 table, two-sided, from Boost.Math's hypergeometric distribution.

namespace vemx::experiment {

/// Table [[a, b], [c, d]] (e.g. anomaly and plain rooms of two conditions). The two-sided p-value: the
/// probability, with the margins fixed, of a table no more likely than this one.
double fisher_exact_two_sided(int a, int b, int c, int d);

}  // namespace vemx::experiment
