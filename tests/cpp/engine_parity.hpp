// The scalar batch and the lanes kernel on the same runs: their rows must be equal bit for bit
// (the kernel runs the scalar path's templated physics on Batch; docs/cpp.md, "One source").
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "hsuv/batch.hpp"

namespace hsuv::testing {

/// Entries whose bits differ (a NaN equals a NaN).
template <class A, class B>
int differing_entries(const A& a, const B& b) {
  int n = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const double x = a(i, j), y = b(i, j);
      if (std::isnan(x) && std::isnan(y)) continue;
      n += std::memcmp(&x, &y, sizeof x) != 0;
    }
  return n;
}

struct BothEngines {
  BatchResult scalar, lanes;
};

/// Runs `values` of `names` on both engines and expects the same status, verdict, metrics and
/// final state for every run, bit for bit.
inline BothEngines expect_engines_bit_identical(const ScenarioConfig& c, const std::vector<std::string>& names,
                                                const RowMatrix& values, int threads = 1, const std::string& what = "") {
  BatchOptions o;
  o.num_threads = threads;
  o.engine = "scalar";
  BothEngines r{run_batch(c, names, values, o), {}};
  o.engine = "lanes";
  r.lanes = run_batch(c, names, values, o);
  EXPECT_EQ(r.scalar.engine, "scalar") << what;
  EXPECT_EQ(r.lanes.engine, "lanes") << what;
  for (Eigen::Index i = 0; i < values.rows(); ++i) {
    EXPECT_EQ(r.lanes.status[i], r.scalar.status[i]) << what << " run " << i;
    EXPECT_EQ(r.lanes.verdict[i], r.scalar.verdict[i]) << what << " run " << i << ": " << r.scalar.verdict_reason[i];
  }
  EXPECT_EQ(differing_entries(r.scalar.metrics, r.lanes.metrics), 0) << what;
  EXPECT_EQ(differing_entries(r.scalar.final_state, r.lanes.final_state), 0) << what;
  return r;
}

}  // namespace hsuv::testing
