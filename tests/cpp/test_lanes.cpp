// The lanes kernel (vectorised across runs), with RK4 and with DOPRI5 and DOP853 (adaptive
// lanes: each lane its own step size): its rows equal the scalar batch's bit for bit (the same templated
// physics on Batch; the same stages, error norm and step-size controller lane by lane), for any
// thread count, chunk and lane position; a single run through the kernel equals its row and its
// scalar run; failing runs get the scalar path's status; non-vectorisable scenarios fall back
// (auto) or raise (lanes).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "hsuv/batch.hpp"
#include "hsuv/lanes.hpp"
#include "engine_parity.hpp"

using namespace hsuv;
using hsuv::testing::expect_engines_bit_identical;

namespace {

ScenarioConfig fig3() { return scenarios::paper_fig3(); }

const std::vector<std::string> kHydro = {"plant.Cy_alpha", "plant.Cy_delta", "plant.Cy_omega", "plant.mz_alpha",
                                         "plant.mz_delta", "plant.mz_omega", "plant.lambda22",  "plant.lambda66",
                                         "plant.Cx"};

/// +/- 20 % hydrodynamic uncertainty around the nominal values.
RowMatrix perturbed(const ScenarioConfig& c, const std::vector<std::string>& names, int n, unsigned seed) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  RowMatrix v(n, static_cast<Eigen::Index>(names.size()));
  for (int i = 0; i < n; ++i)
    for (std::size_t j = 0; j < names.size(); ++j)
      v(i, static_cast<Eigen::Index>(j)) = get_parameter(c, names[j]) * (1.0 + u(gen));
  return v;
}

BatchResult batch(const ScenarioConfig& c, const std::vector<std::string>& names, const RowMatrix& v,
                  const std::string& engine, int threads = 1) {
  BatchOptions o;
  o.engine = engine;
  o.num_threads = threads;
  return run_batch(c, names, v, o);
}

bool rows_equal(const BatchResult& a, Eigen::Index ia, const BatchResult& b, Eigen::Index ib) {
  return std::memcmp(a.metrics.row(ia).data(), b.metrics.row(ib).data(), sizeof(double) * a.metrics.cols()) == 0 &&
         std::memcmp(a.final_state.row(ia).data(), b.final_state.row(ib).data(), sizeof(double) * 6) == 0 &&
         a.status[ia] == b.status[ib] && a.messages[ia] == b.messages[ib];
}

/// The tests below run with RK4 (1 ms), DOPRI5 and DOP853 (adaptive lanes).
class LanesEngine : public ::testing::TestWithParam<IntegratorKind> {
 protected:
  bool adaptive() const { return GetParam() != IntegratorKind::Rk4; }
  ScenarioConfig config(double rtol = 1e-6, double atol = 1e-9) const {
    ScenarioConfig c = fig3();
    c.options.integrator = GetParam();
    c.options.rtol = rtol;
    c.options.atol = atol;
    return c;
  }
};

}  // namespace

TEST_P(LanesEngine, BatchesUseTheLanesKernel) {
  const ScenarioConfig c = config();
  EXPECT_EQ(lanes_config_reason(c), "");
  EXPECT_EQ(batch_engine(c, {"plant.Cx"}, BatchOptions{}), "lanes");
}

TEST_P(LanesEngine, EqualsTheScalarBatchBitForBitOnFig3WithHydrodynamicUncertainty) {
  std::vector<std::pair<double, double>> tolerances = {{1e-6, 1e-9}};
  if (adaptive()) tolerances.push_back({1e-8, 1e-11});  // RK4 reads no tolerance
  for (const auto& tol : tolerances) {
    const ScenarioConfig c = config(tol.first, tol.second);
    const RowMatrix v = perturbed(c, kHydro, 40, 7);
    const auto r = expect_engines_bit_identical(c, kHydro, v, 2, "rtol " + std::to_string(tol.first));
    for (Eigen::Index i = 0; i < v.rows(); ++i) EXPECT_EQ(r.scalar.status[i], 0) << i;
  }
}

TEST_P(LanesEngine, OtherLawsModelsAndHoldsEqualTheScalarBatchBitForBit) {
  struct Case {
    const char* name;
    ScenarioConfig c;
  };
  std::vector<Case> cases;
  {
    ScenarioConfig c = config();
    c.controller.kind = ControllerKind::SlidingMode;
    cases.push_back({"smc", c});
  }
  {
    ScenarioConfig c = config();
    c.controller.kind = ControllerKind::FeedbackLinearization;
    c.model.density = DensityMode::Physical;
    c.controller.model = ControllerModel::Scheduled;
    cases.push_back({"fl physical scheduled", c});
  }
  {
    ScenarioConfig c = config();
    c.controller.adaptive.regressor = AdaptiveRegressor::Scalar;
    c.model.exit_model = ExitModel::Switch;
    c.model.kappa = 1.0;
    c.perturbation.phi_amplitude = 2.0;
    c.command = Command::smooth_step(0.1, 1.0, 2.0);
    cases.push_back({"absmc scalar, switch kappa 1, phi, smooth step", c});
  }
  {
    ScenarioConfig c = config();
    c.model.kappa = 0.5;
    c.model.density = DensityMode::Physical;
    c.controller.model = ControllerModel::Scheduled;
    c.perturbation.moment_amplitude = 2000.0;
    c.perturbation.moment_frequency = 0.3;
    c.perturbation.delta_k3[1] = 1e-4;
    cases.push_back({"absmc physical scheduled kappa 0.5, moment, dk3", c});
  }
  {  // the crossing's general form in group steps (RK4): shed momentum, physical density (the
     // perturbation's density ratio), a moment (the inverse mass's third column), a thrust ramp
    ScenarioConfig c = config();
    c.model.density = DensityMode::Physical;
    c.controller.model = ControllerModel::Water;
    c.model.kappa = 0.5;
    c.perturbation.moment_amplitude = 2000.0;
    c.perturbation.moment_frequency = 0.3;
    c.vehicle.thrust = c.plant_vehicle.thrust = Thrust::ramp(c.plant_vehicle.thrust.T0, 2000.0);
    cases.push_back({"absmc physical, water model, kappa 0.5, moment, thrust ramp", c});
  }
  {
    ScenarioConfig c = config();
    c.controller.kind = ControllerKind::SlidingMode;
    c.controller.model = ControllerModel::Air;
    c.model.hydrodynamics = Hydrodynamics::CrossFlow;
    cases.push_back({"smc air model, cross-flow", c});
  }
  {
    ScenarioConfig c = config();
    c.controller.adaptive.phi_max = 0.5;  // the estimates reach the bound: the projection acts
    cases.push_back({"absmc with the projection active", c});
  }
  if (adaptive()) {
    ScenarioConfig c = config();
    c.options.control_hold = ControlHold::Step;  // sampled at every accepted step: no FSAL
    cases.push_back({"absmc, control held over each step", c});
    c = config(1e-9, 1e-12);
    c.options.max_step = 0.01;
    cases.push_back({"rtol 1e-9, max_step 10 ms", c});
  }
  for (auto& k : cases) {
    const std::vector<std::string> names = {"plant.Cy_alpha", "plant.mz_alpha", "x0.v"};
    const RowMatrix v = perturbed(k.c, names, 18, 3);
    const auto r = expect_engines_bit_identical(k.c, names, v, 1, k.name);
    const auto exit_time = std::find(r.scalar.metric_names.begin(), r.scalar.metric_names.end(), "exit_time");
    const auto column = static_cast<Eigen::Index>(exit_time - r.scalar.metric_names.begin());
    int crossed = 0;
    for (Eigen::Index i = 0; i < v.rows(); ++i) crossed += std::isfinite(r.scalar.metrics(i, column)) ? 1 : 0;
    EXPECT_GT(crossed, 0) << k.name << ": no run reaches the surface";
  }
}

TEST_P(LanesEngine, BitIdenticalAcrossThreadsChunksAndLanes) {
  ScenarioConfig c = config();
  c.options.t_end = 6.0;
  const RowMatrix v = perturbed(c, kHydro, 37, 11);
  const BatchResult one = batch(c, kHydro, v, "lanes", 1);
  const BatchResult two = batch(c, kHydro, v, "lanes", 2);
  for (Eigen::Index i = 0; i < v.rows(); ++i) EXPECT_TRUE(rows_equal(one, i, two, i)) << i;
  // chunks: rows 5..24 alone (run 5 sits in lane 0 here, in lane 5 of the whole batch)
  const RowMatrix part = v.middleRows(5, 20);
  const BatchResult p = batch(c, kHydro, part, "lanes", 1);
  for (Eigen::Index i = 0; i < part.rows(); ++i) EXPECT_TRUE(rows_equal(one, 5 + i, p, i)) << i;
  // the same run in lane 0 and in lane 7 (and in a later group, after lanes were refilled)
  RowMatrix moved(20, v.cols());
  for (int i = 0; i < 20; ++i) moved.row(i) = v.row(30);
  moved.row(7) = v.row(3);
  moved.row(19) = v.row(3);
  const BatchResult m = batch(c, kHydro, moved, "lanes", 1);
  EXPECT_TRUE(rows_equal(one, 3, m, 7));
  EXPECT_TRUE(rows_equal(one, 3, m, 19));
  EXPECT_TRUE(rows_equal(one, 30, m, 0));
}

TEST_P(LanesEngine, SingleRunThroughTheKernelEqualsItsRowAndTheScalarRun) {
  ScenarioConfig c = config();
  c.options.t_end = 6.0;
  const RowMatrix v = perturbed(c, kHydro, 20, 5);
  const BatchResult b = batch(c, kHydro, v, "lanes", 2);
  const LanesKernel kernel(c, kHydro, BatchOptions{}.settle_band);
  for (int i : {0, 13, 19}) {
    ScenarioConfig ci = c;
    for (std::size_t j = 0; j < kHydro.size(); ++j) set_parameter(ci, kHydro[j], v(i, static_cast<Eigen::Index>(j)));
    const LaneRunResult r = kernel.run_one(ci);
    const std::vector<double> mv = r.metrics.values();
    EXPECT_EQ(std::memcmp(mv.data(), b.metrics.row(i).data(), sizeof(double) * mv.size()), 0) << i;
    EXPECT_EQ(std::memcmp(r.metrics.final_state.data(), b.final_state.row(i).data(), sizeof(double) * 6), 0) << i;
    EXPECT_FALSE(r.scalar);
    // through the surface in the kernel itself (its one-lane system), not handed to the scalar path
    EXPECT_TRUE(std::isfinite(r.metrics.exit_time)) << i;
    // the scalar engine's run of the same config: the same steps, the same numbers
    Simulator sim = make_simulator(ci);
    sim.set_metrics_settings(BatchOptions{}.settle_band, ci.verdict.settle_after);
    sim.options().log = LogMode::MetricsOnly;
    const SimulationResult s = sim.run(ci.x0);
    EXPECT_EQ(r.n_steps, s.n_steps) << i;
    if (!adaptive()) {
      EXPECT_GT(r.n_steps, 5000);
      // The crossing takes about 180 steps of 1 ms; with RK4 only those near its three events
      // are the one-lane system's (within 4 dt of motion), the others are group steps.
      EXPECT_GT(r.n_one_lane_steps, 3) << i;
      EXPECT_LT(r.n_one_lane_steps, 60) << i;
    }
    const std::vector<double> sv = s.metrics.values();
    EXPECT_EQ(std::memcmp(mv.data(), sv.data(), sizeof(double) * mv.size()), 0) << i;
  }
}

// Runs through the surface from many starts: deep enough to cross whole, the nose or the CB
// already out, attitudes from nearly level to 69 deg, three laws, both exit models. With RK4 the
// crossing's steps between its events are group steps (a lane starting in the crossing takes
// them first).
TEST_P(LanesEngine, RandomRunsThroughTheSurfaceEqualTheScalarBatchBitForBit) {
  const std::vector<std::string> names = {"x0.v", "x0.omega", "x0.theta", "x0.x0", "plant.mz_alpha"};
  std::mt19937_64 rng(20261225);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const std::pair<ControllerKind, ExitModel> cases[] = {
      {ControllerKind::AdaptiveBackstepping, ExitModel::WettedLength},
      {ControllerKind::SlidingMode, ExitModel::WettedLength},
      {ControllerKind::FeedbackLinearization, ExitModel::WettedLength},
      {ControllerKind::AdaptiveBackstepping, ExitModel::Switch}};  // the regime is the CB's side
  for (const auto& [kind, exit_model] : cases) {
    ScenarioConfig c = config();
    c.controller.kind = kind;
    c.model.exit_model = exit_model;
    c.options.t_end = 3.0;
    const int n = 24;
    RowMatrix v(n, static_cast<Eigen::Index>(names.size()));
    int in_crossing = 0;
    for (int i = 0; i < n; ++i) {
      const double theta = uniform(0.05, 1.2), half = 0.5 * c.plant_vehicle.L * std::cos(theta);
      const double x0 = uniform(-2.5 * half, 0.5 * half);
      in_crossing += std::abs(x0) < half ? 1 : 0;
      v.row(i) << uniform(15.0, 45.0), uniform(-0.2, 0.2), theta, x0, c.plant_vehicle.mz_alpha * uniform(0.8, 1.2);
    }
    const std::string what = "random starts, law " + std::to_string(static_cast<int>(kind)) + ", exit model " +
                             std::to_string(static_cast<int>(exit_model));
    const auto r = expect_engines_bit_identical(c, names, v, 2, what);
    const auto exit_time = std::find(r.scalar.metric_names.begin(), r.scalar.metric_names.end(), "exit_time");
    const auto column = static_cast<Eigen::Index>(exit_time - r.scalar.metric_names.begin());
    int crossed = 0;
    for (Eigen::Index i = 0; i < n; ++i) crossed += std::isfinite(r.scalar.metrics(i, column)) ? 1 : 0;
    EXPECT_GT(crossed, n / 2) << what;
    EXPECT_GT(in_crossing, 0) << what;
    if (adaptive()) continue;
    // the runs that cross do so in the kernel (not handed to the scalar path)
    const LanesKernel kernel(c, names, BatchOptions{}.settle_band);
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(r.scalar.metrics(i, column)) || r.scalar.status[i] != 0) continue;
      ScenarioConfig ci = c;
      for (std::size_t j = 0; j < names.size(); ++j) set_parameter(ci, names[j], v(i, static_cast<Eigen::Index>(j)));
      const LaneRunResult one = kernel.run_one(ci);
      EXPECT_FALSE(one.scalar) << what << " run " << i;
      // its events, located on the double instance, and only the steps within about 4 dt of motion
      // of them (a tilted hull's approach and the crossing between its events are group steps)
      EXPECT_GT(one.n_one_lane_steps, 3) << what << " run " << i;
      // (in switch mode the regime is the CB's side, not the heights' signs: the surface test
      // takes the hull's reach at any attitude there)
      if (exit_model == ExitModel::WettedLength) EXPECT_LT(one.n_one_lane_steps, 100) << what << " run " << i;
    }
  }
}

TEST_P(LanesEngine, StalledAndDivergedRunsGetTheScalarStatus) {
  ScenarioConfig c = config();
  c.options.t_end = 4.0;
  // run 0 nominal; run 1 stalls (huge drag: v < v_min at ~2.5 s); run 2 diverges (unstable pitch,
  // no elevator authority: |omega| > omega_max at ~0.12 s); run 3 has an invalid x0.v
  const std::vector<std::string> n2 = {"plant.Cx", "plant.mz_alpha", "plant.mz_delta", "plant.mz_omega", "x0.v"};
  RowMatrix v(4, 5);
  v << 0.2, 0.4, -0.54, -0.7, 20.0,  //
      300.0, 0.4, -0.54, -0.7, 20.0,  //
      0.2, 40.0, -1e-4, 5.0, 20.0,    //
      0.2, 0.4, -0.54, -0.7, -1.0;
  const BatchResult s = batch(c, n2, v, "scalar");
  const BatchResult l = batch(c, n2, v, "lanes");
  EXPECT_EQ(s.status[0], 0);
  EXPECT_EQ(s.status[1], static_cast<int>(IntegrationStatus::StoppedBySystem));
  EXPECT_NE(s.messages[1].find("stalled"), std::string::npos) << s.messages[1];
  EXPECT_EQ(s.status[2], static_cast<int>(IntegrationStatus::StoppedBySystem));
  EXPECT_NE(s.messages[2].find("diverged"), std::string::npos) << s.messages[2];
  EXPECT_EQ(s.status[3], kBatchRunFailed);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(l.status[i], s.status[i]) << i;
    EXPECT_EQ(l.messages[i], s.messages[i]) << i;
  }
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(rows_equal(s, i, l, i)) << i;
}

// A rate limit the nominal runs exceed for a moment and then stay under: the kernel must stop
// them where the scalar path does, not notice nothing because the run recovers.
TEST_P(LanesEngine, ARateAboveOmegaMaxStopsTheRunAsOnTheScalarPath) {
  ScenarioConfig c = config();
  c.options.t_end = 4.0;  // deep in the water throughout: the vector steps' checks, not the surface's
  c.options.omega_max = 0.03;
  const std::vector<std::string> names = {"plant.Cx"};
  RowMatrix v(5, 1);
  v << 0.2, 0.21, 0.22, 0.23, 0.24;
  const BatchResult s = batch(c, names, v, "scalar");
  const BatchResult l = batch(c, names, v, "lanes");
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(s.status[i], static_cast<int>(IntegrationStatus::StoppedBySystem)) << i;
    EXPECT_NE(s.messages[i].find("omega_max"), std::string::npos) << s.messages[i];
    EXPECT_EQ(l.status[i], s.status[i]) << i;
    EXPECT_EQ(l.messages[i], s.messages[i]) << i;
    EXPECT_TRUE(rows_equal(s, i, l, i)) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Integrators, LanesEngine,
                         ::testing::Values(IntegratorKind::Rk4, IntegratorKind::Dopri5, IntegratorKind::Dop853),
                         [](const ::testing::TestParamInfo<IntegratorKind>& info) {
                           switch (info.param) {
                             case IntegratorKind::Rk4: return std::string("Rk4");
                             case IntegratorKind::Dopri5: return std::string("Dopri5");
                             case IntegratorKind::Dop853: break;
                           }
                           return std::string("Dop853");
                         });

TEST(Lanes, NonVectorisableConfigsFallBackOrRaise) {
  const std::vector<std::string> names = {"plant.Cy_alpha"};
  RowMatrix v(2, 1);
  v << 3.0, 3.3;
  auto check = [&](ScenarioConfig c, const std::string& word) {
    BatchOptions o;
    o.engine = "auto";
    EXPECT_EQ(batch_engine(c, names, o), "scalar") << word;
    o.engine = "lanes";
    try {
      (void)run_batch(c, names, v, o);
      ADD_FAILURE() << "no exception for " << word;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("not vectorisable"), std::string::npos) << e.what();
    }
    o.engine = "auto";
    const BatchResult r = run_batch(c, names, v, o);
    EXPECT_EQ(r.engine, "scalar");
  };
  ScenarioConfig c = fig3();
  c.options.t_end = 0.5;
  {
    ScenarioConfig d = c;
    d.controller.kind = ControllerKind::Pid;
    check(d, "pid");
  }
  {
    ScenarioConfig d = c;
    d.plant_vehicle.actuator_tau = 0.02;
    check(d, "actuator_tau");
  }
  {
    ScenarioConfig d = c;
    d.model.yc_inertia = true;
    check(d, "yc_inertia");
  }
  {
    ScenarioConfig d = c;
    d.options.control_period = 0.01;
    check(d, "control_period");
  }
  // trajectories: auto -> scalar, lanes -> error
  BatchOptions o;
  EXPECT_EQ(o.engine, "auto");  // the default engine
  EXPECT_EQ(batch_engine(c, names, o), "lanes");
  o.engine = "scalar";
  EXPECT_EQ(batch_engine(c, names, o), "scalar");
  o.engine = "auto";
  o.grid = {0.0, 0.25, 0.5};
  EXPECT_EQ(batch_engine(c, names, o), "scalar");
  o.engine = "lanes";
  EXPECT_THROW(batch_engine(c, names, o), std::invalid_argument);
  o.engine = "vector";
  EXPECT_THROW(batch_engine(c, names, o), std::invalid_argument);
  // a per-run value that is not vectorisable: that run goes through the scalar path
  const std::vector<std::string> n2 = {"plant.actuator_tau"};
  RowMatrix v2(2, 1);
  v2 << 0.0, 0.02;
  const BatchResult s = batch(c, n2, v2, "scalar"), l = batch(c, n2, v2, "lanes");
  EXPECT_TRUE(rows_equal(s, 1, l, 1));
  EXPECT_EQ(l.status[0], 0);
}
