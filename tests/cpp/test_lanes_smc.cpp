// The lanes kernel's sliding-mode law against the scalar path run by run, with the SMC gains
// varied per run (each run its own c, k, q_s, delta) for the boundary-layer and the saturation
// switching functions: a fault in the kernel's law shows as a metric difference far above the
// ~1e-12 at which the two engines agree.
#include <gtest/gtest.h>

#include <cmath>

#include "hsuv/batch.hpp"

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
    BatchOptions o;
    o.num_threads = 1;
    o.engine = "scalar";
    const BatchResult s = run_batch(c, names, v, o);
    o.engine = "lanes";
    const BatchResult l = run_batch(c, names, v, o);
    ASSERT_EQ(l.engine, "lanes");
    double worst = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      ASSERT_EQ(s.status[i], 0) << s.messages[i];
      EXPECT_EQ(l.status[i], 0) << l.messages[i];
      for (Eigen::Index k = 0; k < s.metrics.cols(); ++k) {
        const double a = s.metrics(i, k), b = l.metrics(i, k);
        if (std::isnan(a) && std::isnan(b)) continue;
        worst = std::max(worst, std::abs(a - b) / std::max({std::abs(a), std::abs(b), 1e-9}));
      }
      for (int j = 0; j < 6; ++j)
        worst = std::max(worst, std::abs(s.final_state(i, j) - l.final_state(i, j)) /
                                    std::max({std::abs(s.final_state(i, j)), 1e-6}));
    }
    std::printf("lanes vs scalar, SMC gains per run: max relative difference %.3g\n", worst);
    EXPECT_LT(worst, 1e-10);
  }
}
