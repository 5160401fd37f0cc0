#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "vemx/experiment/experiment.hpp"
#include "vemx/experiment/fisher.hpp"

using vemx::experiment::fisher_exact_two_sided;

TEST(Fisher, KnownValues) {
  EXPECT_NEAR(fisher_exact_two_sided(3, 1, 1, 3), 0.4857142857, 1e-9) << "Fisher's tea tasting";
  EXPECT_NEAR(fisher_exact_two_sided(1, 9, 11, 3), 0.0027594, 1e-6) << "the textbook example (Wikipedia)";
  EXPECT_NEAR(fisher_exact_two_sided(0, 0, 0, 0), 1.0, 0.0);
  EXPECT_NEAR(fisher_exact_two_sided(5, 5, 5, 5), 1.0, 1e-12);
  EXPECT_THROW(fisher_exact_two_sided(-1, 0, 0, 0), std::invalid_argument);
}

TEST(Fisher, AgreesWithAnIndependentExactComputationInPython) {
  // The peer: the hypergeometric probabilities from Python's exact integer binomials.
  const int tables[][4] = {{27, 1, 14, 14}, {27, 1, 20, 9}, {0, 10, 10, 0}, {14, 13, 12, 16}, {2, 0, 0, 2}, {7, 2, 3, 9}};
  for (const auto& t : tables) {
    const std::string cmd =
        "/usr/bin/python3 -c \"from math import comb\n"
        "a,b,c,d=" +
        std::to_string(t[0]) + "," + std::to_string(t[1]) + "," + std::to_string(t[2]) + "," + std::to_string(t[3]) +
        "\nr,k,n=a+b,a+c,a+b+c+d\np=lambda x: comb(r,x)*comb(n-r,k-x)/comb(n,k)\n"
        "print(repr(sum(p(x) for x in range(max(0,k+r-n),min(r,k)+1) if p(x)<=p(a)*(1+1e-7))))\"";
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
    ASSERT_TRUE(pipe);
    char buffer[64] = {};
    ASSERT_TRUE(std::fgets(buffer, sizeof buffer, pipe.get()));
    const double expected = std::strtod(buffer, nullptr);
    EXPECT_NEAR(fisher_exact_two_sided(t[0], t[1], t[2], t[3]), expected, 1e-12 + 1e-9 * expected)
        << t[0] << " " << t[1] << " " << t[2] << " " << t[3];
  }
}

TEST(ExperimentPlan, SeedsAndConditionsAreParsedOrRefusedByName) {
  using namespace vemx::experiment;
  EXPECT_EQ(parse_seeds("1-3,7"), (std::vector<std::uint64_t>{1, 2, 3, 7}));
  EXPECT_EQ(parse_seeds("101-110").size(), 10u);
  auto message = [](auto f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message([] { parse_seeds("5-3"); }), "--seeds: '5-3' is an empty range");
  EXPECT_EQ(message([] { parse_seeds(""); }), "--seeds: no seeds in ''");
  EXPECT_EQ(message([] { parse_seeds("1,x"); }), "--seeds: 'x' is not an integer in [0, 18446744073709551615]");
  // A negative seed, or one past 2^64 - 1, is refused (never wrapped or saturated to 18446744073709551615).
  EXPECT_EQ(message([] { parse_seeds("-1"); }), "--seeds: '-1' is not an integer in [0, 18446744073709551615]");
  EXPECT_EQ(message([] { parse_seeds("99999999999999999999"); }), "--seeds: '99999999999999999999' is not an integer in [0, 18446744073709551615]");
  EXPECT_EQ(parse_seeds("18446744073709551615"), (std::vector<std::uint64_t>{18446744073709551615u}));
  EXPECT_EQ(message([] { parse_seeds("1,1"); }), "--seeds: '1,1' names a seed twice");
  EXPECT_EQ(parse_conditions("frontier,lstm-inference"), (std::vector<std::string>{"frontier", "lstm-inference"}));
  EXPECT_EQ(message([] { parse_conditions("frontier,telepathy"); }),
            "--conditions: unknown condition 'telepathy' (known: frontier, vae, lstm-inference, lstm-learning)");
}
