#pragma once
// Bit-for-bit comparison of PSO results: determinism is a contract, so doubles are compared by
// their bytes (memcmp), not with a tolerance and not with == (which would equate 0.0 and -0.0).

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "ehatune/core/pso.hpp"

namespace ehatune::test {

inline bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

inline bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

/// Every field of two iteration reports, doubles bit for bit.
inline void expect_same_report(const IterationReport& a, const IterationReport& b) {
  EXPECT_EQ(a.iteration, b.iteration);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_TRUE(same_bits(a.gbest_position, b.gbest_position)) << "iteration " << a.iteration;
  EXPECT_TRUE(same_bits(a.gbest_cost, b.gbest_cost)) << "iteration " << a.iteration;
  EXPECT_EQ(a.gbest_status, b.gbest_status);
  EXPECT_TRUE(same_bits(a.gbest_violation, b.gbest_violation)) << "iteration " << a.iteration;
  EXPECT_TRUE(same_bits(a.best_cost, b.best_cost)) << "iteration " << a.iteration;
  ASSERT_EQ(a.mean_cost.has_value(), b.mean_cost.has_value());
  if (a.mean_cost) {
    EXPECT_TRUE(same_bits(*a.mean_cost, *b.mean_cost));
  }
  EXPECT_EQ(a.failed, b.failed);
  EXPECT_TRUE(same_bits(a.diversity, b.diversity)) << "iteration " << a.iteration;
  EXPECT_EQ(a.plant_steps, b.plant_steps) << "iteration " << a.iteration;
}

inline void expect_same_history(const std::vector<IterationReport>& a,
                                const std::vector<IterationReport>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) expect_same_report(a[i], b[i]);
}

/// Every field of two swarm states, doubles bit for bit.
inline void expect_same_state(const SwarmState& a, const SwarmState& b) {
  EXPECT_EQ(a.iteration, b.iteration);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.dimension, b.dimension);
  EXPECT_TRUE(same_bits(a.positions, b.positions));
  EXPECT_TRUE(same_bits(a.velocities, b.velocities));
  EXPECT_TRUE(same_bits(a.pbest_positions, b.pbest_positions));
  EXPECT_TRUE(same_bits(a.pbest_costs, b.pbest_costs));
  EXPECT_EQ(a.pbest_status, b.pbest_status);
  EXPECT_TRUE(same_bits(a.pbest_violations, b.pbest_violations));
  EXPECT_TRUE(same_bits(a.gbest_position, b.gbest_position));
  EXPECT_TRUE(same_bits(a.gbest_cost, b.gbest_cost)) << a.gbest_cost << " vs " << b.gbest_cost;
  EXPECT_EQ(a.gbest_status, b.gbest_status);
  EXPECT_EQ(a.rng, b.rng);
  EXPECT_EQ(a.last_improvement, b.last_improvement);
  EXPECT_TRUE(same_bits(a.stall_reference_cost, b.stall_reference_cost));
  EXPECT_TRUE(same_bits(a.gbest_violation, b.gbest_violation));
  EXPECT_TRUE(same_bits(a.stall_reference_violation, b.stall_reference_violation));
}

}  // namespace ehatune::test
