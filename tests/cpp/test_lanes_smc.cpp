// The lanes kernel's sliding-mode law against the scalar path run by run, with the SMC gains
// varied per run (each run its own c, k, q_s, delta) for the boundary-layer and the saturation
// switching functions: a fault in the kernel's law shows as a metric difference far above the
// ~1e-12 at which the two engines agree.
#include <gtest/gtest.h>

#include <cmath>

#include "hsuv/batch.hpp"
#include "engine_parity.hpp"

using namespace hsuv;

TEST(LanesSmc, GainsVariedPerRunAgreeWithScalar) {
  const std::vector<std::string> names = {"controller.c", "controller.k", "controller.q_s", "controller.delta"};
  for (Switching sw : {Switching::BoundaryLayer, Switching::Saturation}) {
    ScenarioConfig c = scenarios::paper_fig3();
    c.controller.kind = ControllerKind::SlidingMode;
    c.controller.sliding_mode.switching = sw;
    const int n = 16;
    RowMatrix v(n, 4);
    for (int i = 0; i < n; ++i) {
      v(i, 0) = 3.0 + 0.25 * i;          // c
      v(i, 1) = 4.0 + 0.5 * (i % 7);     // k
      v(i, 2) = 0.5 + 0.2 * (i % 5);     // q_s: large enough to matter
      v(i, 3) = 0.02 + 0.01 * (i % 4);   // delta
    }
    const auto r = hsuv::testing::expect_engines_bit_identical(c, names, v);
    for (Eigen::Index i = 0; i < n; ++i) {
      ASSERT_EQ(r.scalar.status[i], 0) << r.scalar.messages[i];
      EXPECT_EQ(r.lanes.status[i], 0) << r.lanes.messages[i];
    }
  }
}
