// The verdict of a run: the verdict metrics against the log they come from, judge() on every
// path, laws without a sliding variable (s and V not defined), and the two batch engines (the
// scalar path and the lanes kernel with its own accumulator) agreeing run by run.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "hsuv/batch.hpp"
#include "hsuv/lanes.hpp"
#include "engine_parity.hpp"

using namespace hsuv;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Metrics of a run that reached t_end and tracks well inside the default bounds.
Metrics tracking_metrics() {
  Metrics m;
  m.status = 0;
  m.t_final = 10.0;
  m.exit_time = 5.0;
  m.exit_speed = 30.0;
  m.settling_time = 1.0;
  m.max_e1_settled = 0.1 * kDegree;
  m.max_omega = 0.2;
  m.max_theta_error = 5.0 * kDegree;
  m.final_state << 30.0, 0.0, 0.0, 0.1, 20.0, 5.0;
  return m;
}

Verdict judged(const Metrics& m, bool closed_loop = true, const std::string& message = "") {
  return judge(m, message, VerdictBounds{}, closed_loop, 0.5);
}

/// The verdict metrics computed directly from a log (the columns by name).
struct FromLog {
  double max_e1_settled = 0.0, max_omega = 0.0, max_theta_error = 0.0;
};
FromLog from_log(const SimulationResult& r, double settle_after) {
  FromLog f;
  const double t_last = r.log(r.log.rows() - 1, column::t);
  const double window = std::min(settle_after, t_last);
  for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
    if (r.log(i, column::t) >= window) f.max_e1_settled = std::max(f.max_e1_settled, std::abs(r.log(i, column::e1)));
    f.max_omega = std::max(f.max_omega, std::abs(r.log(i, column::omega)));
    f.max_theta_error =
        std::max(f.max_theta_error, std::abs(r.log(i, column::theta) - r.log(i, column::theta_c)));
  }
  return f;
}

ScenarioConfig exit_water_model() {  // physical density, the paper's water controller model
  ScenarioConfig c = scenarios::paper_fig2();
  c.model.density = DensityMode::Physical;
  c.controller.model = ControllerModel::Water;
  return c;
}

}  // namespace

TEST(Verdict, JudgeTakesEachPathInOrder) {
  EXPECT_EQ(judged(tracking_metrics()).kind, VerdictKind::Tracked);
  EXPECT_TRUE(judged(tracking_metrics()).ok());
  EXPECT_EQ(judged(tracking_metrics(), false).kind, VerdictKind::Completed);

  Metrics m = tracking_metrics();
  m.max_e1_settled = 3.0 * kDegree;
  Verdict v = judged(m);
  EXPECT_EQ(v.kind, VerdictKind::LostTracking);
  EXPECT_FALSE(v.ok());
  EXPECT_NE(v.reason.find("3 deg"), std::string::npos) << v.reason;
  EXPECT_EQ(judged(m, false).kind, VerdictKind::Completed);  // open loop: no tracking to judge

  m = tracking_metrics();
  m.time_saturated = 2.5;
  EXPECT_EQ(judged(m).kind, VerdictKind::Saturated);
  m.max_theta_error = 100.0 * kDegree;  // tumbling outranks saturation
  EXPECT_EQ(judged(m).kind, VerdictKind::Tumbled);
  m = tracking_metrics();
  m.max_omega = 3.0;
  EXPECT_EQ(judged(m).kind, VerdictKind::Tumbled);
  EXPECT_EQ(judged(m, false).kind, VerdictKind::Tumbled);

  m = tracking_metrics();
  m.rms_e1 = std::numeric_limits<double>::infinity();
  v = judged(m);
  EXPECT_EQ(v.kind, VerdictKind::Diverged);
  EXPECT_NE(v.reason.find("rms_e1"), std::string::npos) << v.reason;
  m = tracking_metrics();
  m.non_finite = 4;
  EXPECT_EQ(judged(m).kind, VerdictKind::Diverged);
  m = tracking_metrics();
  m.exit_time = m.exit_speed = kNaN;  // no crossing: NaN by design
  EXPECT_EQ(judged(m).kind, VerdictKind::Tracked);
  m.exit_time = 5.0;  // a crossing without its speed is not
  EXPECT_EQ(judged(m).kind, VerdictKind::Diverged);

  // A run that did not reach t_end: the simulator's message is the reason, whatever the status.
  for (const IntegrationStatus s : {IntegrationStatus::StoppedBySystem, IntegrationStatus::MaxStepsExceeded,
                                    IntegrationStatus::TerminalEvent, IntegrationStatus::Interrupted}) {
    m = tracking_metrics();
    m.status = static_cast<int>(s);
    v = judged(m, true, "why it stopped");
    EXPECT_FALSE(v.ok());
    EXPECT_EQ(v.kind, VerdictKind::Failed);
    EXPECT_EQ(v.reason, "why it stopped");
    m.final_state[0] = 0.3;  // below v_min
    EXPECT_EQ(judged(m, true, "x").kind, VerdictKind::Stalled);
    m.final_state[0] = 30.0;
    m.final_state[2] = 60.0;  // |omega| beyond the bound
    EXPECT_EQ(judged(m, true, "x").kind, VerdictKind::Diverged);
  }
  // A collapsed step size is a stall, whatever the speed.
  for (const IntegrationStatus s : {IntegrationStatus::Stalled, IntegrationStatus::StepSizeTooSmall}) {
    m = tracking_metrics();
    m.status = static_cast<int>(s);
    v = judged(m, true, "the step size collapsed");
    EXPECT_EQ(v.kind, VerdictKind::Stalled);
    EXPECT_EQ(v.reason, "the step size collapsed");
  }
  m = tracking_metrics();
  m.status = static_cast<int>(IntegrationStatus::NonFiniteState);
  EXPECT_EQ(judged(m, true, "x").kind, VerdictKind::Diverged);
  m.status = 1000;  // a status this judge does not know of is still no success
  EXPECT_EQ(judged(m, true, "x").kind, VerdictKind::Failed);
}

TEST(Verdict, BoundsValidate) {
  VerdictBounds b;
  EXPECT_NO_THROW(b.validate());
  for (double VerdictBounds::*f : {&VerdictBounds::settle_after, &VerdictBounds::max_e1_settled,
                                   &VerdictBounds::max_time_saturated, &VerdictBounds::max_theta_error,
                                   &VerdictBounds::max_omega}) {
    VerdictBounds bad;
    bad.*f = -1.0;
    EXPECT_THROW(bad.validate(), std::invalid_argument);
    bad.*f = kNaN;
    EXPECT_THROW(bad.validate(), std::invalid_argument);
  }
  ScenarioConfig c = scenarios::paper_fig2();
  c.verdict.max_omega = 0.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

TEST(Verdict, MetricsMatchTheLogAndTheScenariosAreJudgedTruthfully) {
  struct Case {
    ScenarioConfig config;
    VerdictKind expected;
  };
  const Case cases[] = {{scenarios::paper_fig2(), VerdictKind::Tracked},
                        {scenarios::paper_fig3(), VerdictKind::Tracked},
                        {exit_water_model(), VerdictKind::Tumbled}};
  for (const Case& k : cases) {
    const SimulationResult r = make_simulator(k.config).run(k.config.x0);
    ASSERT_TRUE(r.ok()) << r.message;
    const Metrics m = compute_metrics(r, k.config.plant_vehicle.delta_max, 0.2 * kDegree, k.config.verdict.settle_after);
    const FromLog f = from_log(r, k.config.verdict.settle_after);
    EXPECT_EQ(m.max_e1_settled, f.max_e1_settled);
    EXPECT_EQ(m.max_omega, f.max_omega);
    EXPECT_EQ(m.max_theta_error, f.max_theta_error);
    EXPECT_EQ(m.non_finite, 0.0);
    const Verdict v = judge(m, r.message, k.config);
    EXPECT_EQ(v.kind, k.expected) << to_string(v.kind) << ": " << v.reason;
  }
}

TEST(Verdict, LawsWithoutASlidingVariableLogItAsNotDefined) {
  ScenarioConfig c = scenarios::paper_fig2();
  c.options.t_end = 1.0;
  c.controller.kind = ControllerKind::FeedbackLinearization;
  SimulationResult r = make_simulator(c).run(c.x0);
  ASSERT_EQ(r.undefined_columns, std::vector<std::string>{"s"});
  for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
    EXPECT_TRUE(std::isnan(r.log(i, column::s)));
    EXPECT_TRUE(std::isfinite(r.log(i, column::lyapunov)));
  }
  Metrics m = compute_metrics(r, c.plant_vehicle.delta_max);
  EXPECT_EQ(m.non_finite, 0.0);  // s is NaN by design
  EXPECT_EQ(judge(m, r.message, c).kind, VerdictKind::Tracked);
  // A NaN in a column the law defines is counted, and the run is no success.
  r.log(r.log.rows() / 2, column::lyapunov) = kNaN;
  r.log(r.log.rows() / 2, column::delta_e_cmd) = std::numeric_limits<double>::infinity();
  m = compute_metrics(r, c.plant_vehicle.delta_max);
  EXPECT_EQ(m.non_finite, 2.0);
  EXPECT_EQ(judge(m, r.message, c).kind, VerdictKind::Diverged);

  c.controller.kind = ControllerKind::Pid;
  EXPECT_EQ(make_simulator(c).run(c.x0).undefined_columns, (std::vector<std::string>{"s", "lyapunov"}));
  c.controller.kind = ControllerKind::OpenLoop;
  r = make_simulator(c).run(c.x0);
  EXPECT_EQ(r.undefined_columns, (std::vector<std::string>{"s", "lyapunov"}));
  EXPECT_EQ(judge(compute_metrics(r, c.plant_vehicle.delta_max), r.message, c).kind, VerdictKind::Completed);
  c.controller.kind = ControllerKind::SlidingMode;
  EXPECT_TRUE(make_simulator(c).run(c.x0).undefined_columns.empty());
}

TEST(Verdict, ScalarAndLanesEnginesGiveTheSameVerdictPerRun) {
  // paper-fig3 in physical density with the scheduled model under a 20 % spread of the plant's
  // derivatives, and a tracking bound tight enough that some runs fail it.
  ScenarioConfig c = scenarios::paper_fig3();
  c.model.density = DensityMode::Physical;
  c.controller.model = ControllerModel::Scheduled;
  c.verdict.max_e1_settled = 0.03 * kDegree;
  const std::vector<std::string> names = {"plant.Cy_alpha", "plant.mz_alpha", "plant.mz_delta", "plant.lambda22"};
  const int n = 48;
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  RowMatrix values(n, static_cast<Eigen::Index>(names.size()));
  for (int i = 0; i < n; ++i)
    for (std::size_t j = 0; j < names.size(); ++j)
      values(i, static_cast<Eigen::Index>(j)) = get_parameter(c, names[j]) * (1.0 + u(gen));
  values(0, 0) = kNaN;  // a run that fails to start: failed in both engines
  const auto both = hsuv::testing::expect_engines_bit_identical(c, names, values, 2);
  const BatchResult& scalar = both.scalar;
  const BatchResult& lanes = both.lanes;
  const auto col = [&](const char* name) {
    const auto it = std::find(scalar.metric_names.begin(), scalar.metric_names.end(), name);
    return static_cast<Eigen::Index>(it - scalar.metric_names.begin());
  };
  int tracked = 0, lost = 0;
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(scalar.verdict[i], lanes.verdict[i]) << i << ": " << scalar.verdict_reason[i] << " / " << lanes.verdict_reason[i];
    if (i == 0) {
      EXPECT_EQ(scalar.verdict[i], VerdictKind::Failed);
      continue;
    }
    EXPECT_EQ(lanes.metrics(i, col("non_finite")), 0.0);
    tracked += scalar.verdict[i] == VerdictKind::Tracked;
    lost += scalar.verdict[i] == VerdictKind::LostTracking;
    // The verdict is the bound on max |e1| after the settling window (nothing else fails here).
    EXPECT_EQ(scalar.verdict[i] == VerdictKind::Tracked, scalar.metrics(i, col("max_e1_settled")) <= c.verdict.max_e1_settled);
  }
  EXPECT_GT(tracked, 0);
  EXPECT_GT(lost, 0);
}

TEST(Verdict, ATumblingRunIsJudgedTheSameByBothEngines) {
  const ScenarioConfig c = exit_water_model();
  RowMatrix values(2, 1);
  values << get_parameter(c, "plant.Cy_alpha"), 1.1 * get_parameter(c, "plant.Cy_alpha");
  BatchOptions o;
  o.num_threads = 1;
  for (const char* engine : {"scalar", "lanes"}) {
    o.engine = engine;
    const BatchResult r = run_batch(c, {"plant.Cy_alpha"}, values, o);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(r.verdict[i], VerdictKind::Tumbled) << engine << ": " << r.verdict_reason[i];
      EXPECT_NE(r.verdict_reason[i].find("theta - theta_c"), std::string::npos) << r.verdict_reason[i];
    }
  }
  // run_one of the kernel and the single scalar run agree with the batch rows.
  const LanesKernel kernel(c, {}, 0.2 * kDegree);
  const LaneRunResult one = kernel.run_one(c);
  EXPECT_EQ(judge(one.metrics, one.message, c).kind, VerdictKind::Tumbled);
}
