// Open-loop simulation against closed forms (issue: foundation, item 8). Mirrored by
// tests/python/test_simulate.py (test_surge_only_motion_matches_closed_form, ...).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/simulator.hpp"

using namespace hsuv;

namespace {

/// Vertical rise, fully submerged, no incidence: pure surge,
///   (m + l11) v' = T - (G - B) - (rho S Cx / 2) v^2  =>  v' = a - b v^2,
///   v(t) = w tanh(sqrt(ab) t + c), w = sqrt(a/b), c = atanh(v0/w),
///   x0(t) = x0(0) + ln(cosh(sqrt(ab) t + c) / cosh(c)) / b.
struct Surge {
  double a, b, v0, x00;
  double w() const { return std::sqrt(a / b); }
  double c() const { return std::atanh(v0 / w()); }
  double v(double t) const { return w() * std::tanh(std::sqrt(a * b) * t + c()); }
  double x0(double t) const { return x00 + std::log(std::cosh(std::sqrt(a * b) * t + c()) / std::cosh(c())) / b; }
  /// Time at which x0 reaches `h` (inverse of x0(t)).
  double time_at(double h) const { return (std::acosh(std::cosh(c()) * std::exp(b * (h - x00))) - c()) / std::sqrt(a * b); }
};

Surge surge_of(const Model& model, double v0, double x00) {
  const VehicleParams& p = model.vehicle();
  const Environment& e = model.environment();
  const double M = p.m + p.lambda11;
  const double dG = p.m * e.g - e.rho_water * e.g * p.V;
  return {(p.thrust.value(0.0) - dG) / M, 0.5 * e.rho_water * p.S * p.Cx / M, v0, x00};
}

SimulationResult run_open_loop(const Model& model, const Vector6& x0, double t_end, IntegratorKind kind) {
  SimulationOptions so;
  so.integrator = kind;
  so.t_end = t_end;
  so.dt = 1e-3;
  so.rtol = 1e-11;
  so.atol = 1e-11;
  const Simulator sim(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(0.0)), ReferenceModel{},
                      Command{}, Perturbation{}, so);
  return sim.run(x0);
}

}  // namespace

TEST(Simulator, SurgeOnlyMotionMatchesClosedForm) {
  const Model model;  // torpedo_533, yc = 0: theta = 0 is an equilibrium of the pitch channel
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -150.0, 0.0;
  const Surge s = surge_of(model, 20.0, -150.0);
  for (const IntegratorKind kind : {IntegratorKind::Rk4, IntegratorKind::Dopri5}) {
    const SimulationResult r = run_open_loop(model, x0, 3.0, kind);
    ASSERT_TRUE(r.ok()) << r.message;
    double worst_v = 0.0, worst_x = 0.0;
    for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
      const double t = r.log(i, column::t);
      worst_v = std::max(worst_v, std::abs(r.log(i, column::v) - s.v(t)));
      worst_x = std::max(worst_x, std::abs(r.log(i, column::x0) - s.x0(t)));
      EXPECT_EQ(r.log(i, column::alpha), 0.0);
      EXPECT_EQ(r.log(i, column::omega), 0.0);
    }
    EXPECT_LT(worst_v, 1e-9) << (kind == IntegratorKind::Rk4 ? "rk4" : "dopri5");
    EXPECT_LT(worst_x, 1e-8);
  }
}

TEST(Simulator, NoseEventLocatedToClosedFormTime) {
  // Start 10 m below: the nose (L/2 above the CB) reaches the surface while still in pure surge.
  const Model model;
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -10.0, 0.0;
  const Surge s = surge_of(model, 20.0, -10.0);
  const double t_nose = s.time_at(-model.vehicle().L / 2);
  for (const IntegratorKind kind : {IntegratorKind::Rk4, IntegratorKind::Dopri5}) {
    const SimulationResult r = run_open_loop(model, x0, 0.5, kind);
    ASSERT_TRUE(r.ok()) << r.message;
    ASSERT_FALSE(r.events.empty());
    EXPECT_EQ(r.events.front().name, "nose_reaches_surface");
    EXPECT_NEAR(r.events.front().t, t_nose, 1e-9);
  }
}

TEST(Simulator, BuoyancyAndAddedMassVanishAfterTailLeaves) {
  // After tail_leaves_surface the plant must equal the bare rigid body in air.
  const Model model;
  Vector6 x0;
  x0 << 30.0, 0.0, 0.0, 0.0, -4.0, 0.0;
  const SimulationResult r = run_open_loop(model, x0, 1.0, IntegratorKind::Dopri5);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.events.size(), 3u);
  EXPECT_EQ(r.events[0].name, "nose_reaches_surface");
  EXPECT_EQ(r.events[1].name, "cb_crosses_surface");
  EXPECT_EQ(r.events[2].name, "tail_leaves_surface");
  double prev_sigma = 1.0;
  for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
    const double sigma = r.log(i, column::sigma);
    EXPECT_LE(sigma, prev_sigma + 1e-12);  // monotone through a vertical exit
    prev_sigma = sigma;
    if (r.log(i, column::t) > r.events[2].t) {
      EXPECT_EQ(sigma, 0.0);
      EXPECT_EQ(static_cast<int>(r.log(i, column::regime)), static_cast<int>(Regime::Air));
    }
  }
  // In air, vertical: v' = (T - G - rho_air S Cx v^2 / 2) / m (no added mass, no buoyancy).
  const VehicleParams& p = model.vehicle();
  const Eigen::Index last = r.log.rows() - 1;
  Vector6 x = Vector6::Zero();
  x << r.log(last, column::v), 0.0, 0.0, 0.0, r.log(last, column::x0), 0.0;
  const double v = x[0];
  const double expected = (p.thrust.value(1.0) - p.m * 9.80665 - 0.5 * 1.225 * p.S * p.Cx * v * v) / p.m;
  EXPECT_NEAR(model.derivatives(1.0, x, 0.0)[0], expected, 1e-12 * std::abs(expected));
}

TEST(Simulator, StallStopsWithMessage) {
  VehicleParams p = presets::torpedo_533();
  p.thrust = Thrust::constant(0.0);
  const Model model(p);
  Vector6 x0;
  x0 << 5.0, 0.0, 0.0, 0.0, -100.0, 0.0;
  const SimulationResult r = run_open_loop(model, x0, 20.0, IntegratorKind::Rk4);
  EXPECT_EQ(r.status, IntegrationStatus::StoppedBySystem);
  EXPECT_NE(r.message.find("v_min"), std::string::npos) << r.message;
  // every column but s and V, which an open-loop elevator does not define (NaN by design)
  EXPECT_EQ(r.undefined_columns, (std::vector<std::string>{"s", "lyapunov"}));
  EXPECT_TRUE(r.log.leftCols(column::s).allFinite());
  EXPECT_TRUE(r.log.middleCols(column::s + 1, column::lyapunov - column::s - 1).allFinite());
  EXPECT_TRUE(r.log.rightCols(r.log.cols() - column::lyapunov - 1).allFinite());
}

TEST(Simulator, BadInputsThrow) {
  const Model model;
  SimulationOptions so;
  so.t_end = -1.0;
  EXPECT_THROW(Simulator(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(0.0)), ReferenceModel{},
                         Command{}, Perturbation{}, so),
               std::invalid_argument);
  so.t_end = 1.0;
  so.t_eval = {0.5, 0.2};
  EXPECT_THROW(Simulator(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(0.0)), ReferenceModel{},
                         Command{}, Perturbation{}, so),
               std::invalid_argument);
  const Simulator sim(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(0.0)));
  Vector6 bad;
  bad << 20.0, std::nan(""), 0.0, 0.0, -10.0, 0.0;
  EXPECT_THROW(sim.run(bad), std::invalid_argument);
}

TEST(Simulator, RunsThatCannotFinishAreRefusedOrStopped) {
  const Model model;
  SimulationOptions so;
  so.t_end = 1e6;  // 1e9 RK4 steps > max_steps: refused before it starts
  EXPECT_THROW(Simulator(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(0.0)), ReferenceModel{},
                         Command{}, Perturbation{}, so),
               std::invalid_argument);
  so.t_end = 1.0;
  so.max_log_rows = 100;  // the per-step log would need 1001 rows
  const Simulator sim(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(0.0)), ReferenceModel{},
                      Command{}, Perturbation{}, so);
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -150.0, 0.0;
  const SimulationResult r = sim.run(x0);
  EXPECT_EQ(r.status, IntegrationStatus::StoppedBySystem);
  EXPECT_NE(r.message.find("max_log_rows"), std::string::npos) << r.message;
  EXPECT_LE(r.log.rows(), 102);
}
