// The batch's outputs: the grid against the simulator's own log (the data the interpolation reads):
// with the switch exit model and kappa > 0 the velocities jump at the CB crossing, and a grid
// time equal to a logged time -- the jump's among them -- must give that row exactly (the row at
// or before the grid time, never an interpolation towards the row before it, which differs by
// round-off where a column changes sign or scale, and by the whole jump if rows coincide).
#include <algorithm>
#include <thread>
#include <gtest/gtest.h>

#include <cmath>

#include "hsuv/batch.hpp"

using namespace hsuv;

TEST(BatchGridJump, GridTimesAtLoggedTimesAndAtTheJumpGiveTheRows) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.model.exit_model = ExitModel::Switch;
  c.model.kappa = 1.0;
  const SimulationResult r = make_simulator(c).run(c.x0);
  ASSERT_TRUE(r.ok()) << r.message;
  const RowMatrix& L = r.log;
  double t_jump = NAN;
  for (const auto& e : r.events)
    if (e.name == "cb_crosses_surface") t_jump = e.t;
  ASSERT_TRUE(std::isfinite(t_jump));

  const std::vector<std::string> names = {"v", "omega", "x0", "e1", "e2", "s", "delta_e", "theta_c"};
  const std::vector<int> cols = {column::v, column::omega, column::x0, column::e1, column::e2, column::s,
                                 column::delta_e, column::theta_c};
  BatchOptions o;
  o.num_threads = 1;
  o.trajectory_columns = names;
  std::vector<Eigen::Index> rows;
  Eigen::Index jump_row = -1;
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    if (!o.grid.empty() && !(L(i, column::t) > o.grid.back())) {
      rows.back() = i;  // rows at one time: the grid takes the last of them
      continue;
    }
    o.grid.push_back(L(i, column::t));
    rows.push_back(i);
    if (L(i, column::t) == t_jump) jump_row = i;
  }
  ASSERT_GE(jump_row, 1) << "the jump is a logged time";
  ASSERT_GT(std::abs(L(jump_row, column::v) - L(jump_row - 1, column::v)), 0.1);  // kappa > 0: v jumps

  const BatchResult b = run_batch(c, {}, RowMatrix(1, 0), o);
  ASSERT_EQ(b.status[0], 0) << b.messages[0];
  const Eigen::Index C = static_cast<Eigen::Index>(cols.size());
  long inexact_towards_previous = 0;  // where a + 1 * (b - a) != b: the test's power
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Eigen::Index i = rows[k];
    for (Eigen::Index j = 0; j < C; ++j) {
      const double want = L(i, cols[j]);
      ASSERT_EQ(b.trajectories(0, static_cast<Eigen::Index>(k) * C + j), want)
          << names[j] << " at t = " << L(i, column::t) << (i == jump_row ? " (the jump)" : "");
      if (k > 0) {
        const double prev = L(rows[k - 1], cols[j]);
        inexact_towards_previous += (prev + 1.0 * (want - prev)) != want;
      }
    }
  }
  EXPECT_GT(inexact_towards_previous, 0);
}

// Documented: never more threads than runs or cores (and at least one).
TEST(BatchThreads, NeverMoreThreadsThanRunsOrCores) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(batch_thread_count(8, 1), 1);
  EXPECT_EQ(batch_thread_count(8, 3), std::min(3, cores));
  EXPECT_EQ(batch_thread_count(2, 100), std::min(2, cores));
  EXPECT_EQ(batch_thread_count(0, 100), cores);
  EXPECT_EQ(batch_thread_count(1 << 20, 1L << 40), cores);
  EXPECT_EQ(batch_thread_count(0, 1), 1);
  EXPECT_EQ(batch_thread_count(4, 0), 1);
}

// A run that stops early (here: |omega| passes a low omega_max) has no state after its last log
// row: the grid says NaN there, and the logged values up to it.
TEST(BatchGridJump, GridAfterAnEarlyStopIsNaN) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.options.omega_max = 0.02;
  const SimulationResult r = make_simulator(c).run(c.x0);
  ASSERT_FALSE(r.ok());
  const double t_last = r.log(r.log.rows() - 1, column::t);
  ASSERT_LT(t_last, 0.5 * c.options.t_end);
  BatchOptions o;
  o.num_threads = 1;
  o.trajectory_columns = {"theta", "v"};
  o.grid = {0.0, t_last, t_last + 0.01, 0.5 * c.options.t_end, c.options.t_end};
  const BatchResult b = run_batch(c, {}, RowMatrix(1, 0), o);
  EXPECT_EQ(b.trajectories(0, 0), r.log(0, column::theta));
  EXPECT_EQ(b.trajectories(0, 2), r.log(r.log.rows() - 1, column::theta));  // the last row itself
  EXPECT_EQ(b.trajectories(0, 3), r.log(r.log.rows() - 1, column::v));
  for (int k = 2; k < 5; ++k)
    for (int j = 0; j < 2; ++j) EXPECT_TRUE(std::isnan(b.trajectories(0, 2 * k + j))) << k << " " << j;
}
