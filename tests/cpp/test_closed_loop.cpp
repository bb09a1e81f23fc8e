// Closed-loop tests (docs/controllers.md, docs/scenarios.md): the sliding variable against the
// scalar reaching-law ODE (integrated here by a fine RK4), the adaptive Lyapunov function,
// chattering, sampling / saturation / rate limit / lag plumbing, plant-only perturbations, stops
// with a message, and the paper's exit-water-model finding. Names match
// tests/python/test_closed_loop.py.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <stdexcept>

#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/simulator.hpp"

using namespace hsuv;

namespace {

constexpr double kPiC = 3.14159265358979323846;
constexpr double kDeg = kPiC / 180.0;

Model paper_model(VehicleParams v = presets::torpedo_533()) {
  ModelOptions o;
  o.density = DensityMode::Paper;
  return Model(v, presets::torpedo_533_environment(), o);
}

Vector6 deep(double x0 = -500.0) {
  Vector6 x;
  x << 20.0, 0.0, 0.0, 0.0, x0, 0.0;
  return x;
}

double col(const SimulationResult& r, Eigen::Index i, int c) { return r.log(i, c); }

double bump(double t) {  // smooth plant-only pitch-acceleration pulse, 2 sin^2(pi t / 0.3) on [0, 0.3]
  return t < 0.3 ? 2.0 * std::pow(std::sin(kPiC * t / 0.3), 2) : 0.0;
}

SimulationOptions dopri_continuous(double t_end, double rtol = 1e-11, double atol = 1e-13) {
  SimulationOptions o;
  o.integrator = IntegratorKind::Dopri5;
  o.t_end = t_end;
  o.rtol = rtol;
  o.atol = atol;
  o.control_hold = ControlHold::Continuous;
  return o;
}

/// A controller that commands `value` from t >= t_step on (open loop), for the actuator tests.
class StepCommand final : public Controller {
 public:
  StepCommand(double t_step, double value) : t_step_(t_step), value_(value) {}
  std::string name() const override { return "step"; }
  ControlOutput evaluate(const ControlInput& in, const double*, double*) const override {
    ControlOutput o;
    o.delta_cmd = in.t >= t_step_ ? value_ : 0.0;
    return o;
  }

 private:
  double t_step_, value_;
};

/// The SMC of eq. (9) written here over Model::f3_g3 (state deep: sigma = 1 = the water model).
class MySmc final : public Controller {
 public:
  explicit MySmc(Model m) : m_(std::move(m)) {}
  std::string name() const override { return "my_smc"; }
  ControlOutput evaluate(const ControlInput& in, const double*, double*) const override {
    const PitchChannel pc = m_.f3_g3(in.t, in.x);
    const double e1 = in.x[3] - in.z1r, e2 = in.x[2] - in.z2r, s = 5.0 * e1 + e2;
    ControlOutput o;
    o.delta_cmd = (in.z2r_dot - pc.f3 - 5.0 * e2 - 8.0 * s - 0.01 * s / (std::abs(s) + 0.05)) / pc.g3;
    o.s = s;
    o.lyapunov = 0.5 * s * s;
    return o;
  }

 private:
  Model m_;
};

}  // namespace

// ------------------------------------------------------------------------------------------------
TEST(ClosedLoop, SmcSlidingVariableObeysReachingLaw) {
  // Exact model, e(0) = 0; the pulse creates the error. s_dot = -k s - q_s l(s) + bump(t),
  // e1_dot = -c e1 + s, integrated below by RK4 at 1e-4 s. Measured max |s - s_ode| ~ 1e-12.
  const Model model = paper_model();
  auto ctl = std::make_shared<SlidingModeController>(model);
  Perturbation p;
  p.delta_f3_fn = bump;
  SimulationOptions opt = dopri_continuous(3.0);
  for (int i = 0; i <= 300; ++i) opt.t_eval.push_back(0.01 * i);
  const SimulationResult r = Simulator(model, ctl, ReferenceModel{}, Command::sine(5 * kDeg, 0.1), p, opt).run(deep());
  ASSERT_TRUE(r.ok()) << r.message;
  auto f = [](double t, const double y[2], double dy[2]) {
    dy[0] = -8.0 * y[0] - 0.01 * y[0] / (std::abs(y[0]) + 0.05) + bump(t);
    dy[1] = -5.0 * y[1] + y[0];
  };
  double y[2] = {0.0, 0.0}, t = 0.0, worst_s = 0.0, worst_e = 0.0, max_s = 0.0;
  const double h = 1e-4;
  for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
    const double te = col(r, i, column::t);
    while (t < te - 1e-12) {
      double k1[2], k2[2], k3[2], k4[2], yt[2];
      f(t, y, k1);
      for (int j = 0; j < 2; ++j) yt[j] = y[j] + 0.5 * h * k1[j];
      f(t + 0.5 * h, yt, k2);
      for (int j = 0; j < 2; ++j) yt[j] = y[j] + 0.5 * h * k2[j];
      f(t + 0.5 * h, yt, k3);
      for (int j = 0; j < 2; ++j) yt[j] = y[j] + h * k3[j];
      f(t + h, yt, k4);
      for (int j = 0; j < 2; ++j) y[j] += h / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
      t += h;
    }
    worst_s = std::max(worst_s, std::abs(col(r, i, column::s) - y[0]));
    worst_e = std::max(worst_e, std::abs(col(r, i, column::e1) - y[1]));
    max_s = std::max(max_s, std::abs(y[0]));
  }
  EXPECT_GT(max_s, 0.1);
  EXPECT_LT(worst_s, 1e-9);
  EXPECT_LT(worst_e, 1e-10);
}

namespace {
SimulationResult adaptive_run(AdaptiveRegressor reg, const Vector5& phi, double t_end, double amp_deg, double f_hz,
                              double dt_eval = 0.0) {
  const Model model = paper_model();
  const Vector5 scale = (Vector5() << 6.0, 45.0, 6.0, 1.0, 1.0).finished();
  AdaptiveSettings st;
  st.regressor = reg;
  st.phi_reference = phi;
  Perturbation p;
  p.delta_k3 = reg == AdaptiveRegressor::Vector ? Vector5(phi.cwiseQuotient(scale))
                                                : Vector5(Vector5::Constant(phi[0]).cwiseQuotient(scale));
  SimulationOptions opt = dopri_continuous(t_end, 1e-10, 1e-12);
  if (dt_eval > 0)
    for (int i = 0; i * dt_eval <= t_end + 1e-12; ++i) opt.t_eval.push_back(std::min(i * dt_eval, t_end));
  auto ctl = std::make_shared<AdaptiveBacksteppingSMC>(model, st);
  return Simulator(model, ctl, ReferenceModel{}, Command::sine(amp_deg * kDeg, f_hz), p, opt).run(deep(-5000.0));
}
}  // namespace

TEST(ClosedLoop, AdaptiveLyapunovNonIncreasing) {
  // Constant true phi with exactly the controller's structure (r = 1 submerged): V never
  // increases (measured max increase -1e-9 vector, +5e-33 scalar).
  const Vector5 phi_v = (Vector5() << 0.5, -0.4, 0.3, 0.8, 1.5).finished();
  const Vector5 phi_s = (Vector5() << 0.7, 0, 0, 0, 0).finished();
  for (AdaptiveRegressor reg : {AdaptiveRegressor::Vector, AdaptiveRegressor::Scalar}) {
    const Vector5& phi = reg == AdaptiveRegressor::Vector ? phi_v : phi_s;
    const SimulationResult r = adaptive_run(reg, phi, 10.0, 5.0, 0.1, 1e-3);
    ASSERT_TRUE(r.ok()) << r.message;
    ASSERT_EQ(r.log.rows(), 10001);
    const double V0 = col(r, 0, column::lyapunov);
    // V(t) - V(0) = -int (c e1^2 + k s^2 + q_s s l(s)) dt: composite Simpson at even rows
    // (measured residual 7e-10 V(0))
    auto vdot = [&](Eigen::Index i) {
      const double e1 = col(r, i, column::e1), s = col(r, i, column::s);
      return -(5.0 * e1 * e1 + 8.0 * s * s + 0.01 * s * s / (std::abs(s) + 0.05));
    };
    double integral = 0.0, worst_identity = 0.0;
    for (Eigen::Index i = 2; i < r.log.rows(); i += 2) {
      integral += 1e-3 / 3.0 * (vdot(i - 2) + 4.0 * vdot(i - 1) + vdot(i));
      worst_identity = std::max(worst_identity, std::abs(col(r, i, column::lyapunov) - V0 - integral));
    }
    EXPECT_LT(worst_identity, 1e-8 * V0);
    const int n = reg == AdaptiveRegressor::Vector ? 5 : 1;
    EXPECT_NEAR(V0, phi.head(n).squaredNorm() / 40.0, 1e-15);
    double max_inc = -1e300;
    for (Eigen::Index i = 1; i < r.log.rows(); ++i)
      max_inc = std::max(max_inc, col(r, i, column::lyapunov) - col(r, i - 1, column::lyapunov));
    EXPECT_LE(max_inc, 1e-9 * V0);
    EXPECT_LT(col(r, r.log.rows() - 1, column::lyapunov), 0.9 * V0);
    // the logged V is e1^2/2 + s^2/2 + |phi - phihat|^2/(2 gamma)
    for (Eigen::Index i = 0; i < r.log.rows(); i += 37) {
      double tilde = 0.0;
      for (int j = 0; j < n; ++j) tilde += std::pow(phi[j] - col(r, i, column::count + j), 2);
      const double e1 = col(r, i, column::e1), s = col(r, i, column::s);
      EXPECT_NEAR(col(r, i, column::lyapunov), 0.5 * e1 * e1 + 0.5 * s * s + tilde / 40.0, 1e-14);
    }
  }
}

TEST(ClosedLoop, AdaptiveScalarEstimateConverges) {
  const Vector5 phi = (Vector5() << 0.7, 0, 0, 0, 0).finished();
  const SimulationResult r = adaptive_run(AdaptiveRegressor::Scalar, phi, 10.0, 5.0, 0.1);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(col(r, r.log.rows() - 1, column::count), 0.7, 1e-6);  // measured < 1e-9
  double late = 0.0;
  for (Eigen::Index i = 0; i < r.log.rows(); ++i)
    if (col(r, i, column::t) > 5.0) late = std::max(late, std::abs(col(r, i, column::e1)));
  EXPECT_LT(late, 1e-6 * kDeg);
}

TEST(ClosedLoop, BoundaryLayerReducesChattering) {
  // RK4 1 ms, q_s = 0.5 > |Delta(t)| = |0.3 sin 2t|: sign(s) chatters. Measured TV(delta_e):
  // sign 73.8 rad, boundary layer 0.046 rad, factor 1609.
  const Model model = paper_model();
  Perturbation p;
  p.delta_f3_fn = [](double t) { return 0.3 * std::sin(2.0 * t); };
  SimulationOptions opt;
  opt.t_end = 5.0;
  double tv[2];
  for (int k = 0; k < 2; ++k) {
    SlidingModeGains g;
    g.q_s = 0.5;
    g.switching = k == 0 ? Switching::Sign : Switching::BoundaryLayer;
    auto ctl = std::make_shared<SlidingModeController>(model, g);
    const SimulationResult r = Simulator(model, ctl, ReferenceModel{}, Command{}, p, opt).run(deep());
    ASSERT_TRUE(r.ok());
    tv[k] = 0.0;
    for (Eigen::Index i = 1; i < r.log.rows(); ++i) tv[k] += std::abs(col(r, i, column::delta_e) - col(r, i - 1, column::delta_e));
  }
  EXPECT_GT(tv[0], 200.0 * tv[1]) << "sign " << tv[0] << " boundary layer " << tv[1];
}

TEST(ClosedLoop, ControlPeriodHoldsElevator) {
  const Model model = paper_model();
  Perturbation p;
  p.delta_f3_fn = [](double t) { return 0.5 * std::sin(3.0 * t); };
  auto ctl = std::make_shared<SlidingModeController>(model);
  for (IntegratorKind kind : {IntegratorKind::Rk4, IntegratorKind::Dopri5}) {
    SimulationOptions opt;
    opt.integrator = kind;
    opt.t_end = 1.0;
    opt.control_period = 0.01;
    const SimulationResult r = Simulator(model, ctl, ReferenceModel{}, Command{}, p, opt).run(deep());
    ASSERT_TRUE(r.ok());
    std::set<double> values;
    int grid_rows = 0;
    for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
      const double t = col(r, i, column::t);
      const long k = static_cast<long>(std::floor(t / 0.01 + 1e-7));
      grid_rows += std::abs(t / 0.01 - std::round(t / 0.01)) < 1e-9;
      values.insert(col(r, i, column::delta_e));
      if (i > 0 && static_cast<long>(std::floor(col(r, i - 1, column::t) / 0.01 + 1e-7)) == k)
        EXPECT_EQ(col(r, i, column::delta_e), col(r, i - 1, column::delta_e)) << "t = " << t;
    }
    EXPECT_EQ(grid_rows, 101);
    EXPECT_GT(values.size(), 95u);
  }
}

TEST(ClosedLoop, ActuatorSaturation) {
  const Model model = paper_model();
  auto ctl = std::make_shared<SlidingModeController>(model);
  SimulationOptions opt;
  opt.t_end = 2.0;
  const SimulationResult r =
      Simulator(model, ctl, ReferenceModel::from_wn_zeta(5.0, 0.7), Command::step(40 * kDeg), Perturbation{}, opt).run(deep());
  double max_cmd = 0.0, max_app = 0.0;
  for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
    max_cmd = std::max(max_cmd, std::abs(col(r, i, column::delta_e_cmd)));
    max_app = std::max(max_app, std::abs(col(r, i, column::delta_e)));
  }
  EXPECT_GT(max_cmd, 1.2 * 30 * kDeg);
  EXPECT_LE(max_app, 30 * kDeg);
  EXPECT_DOUBLE_EQ(max_app, 30 * kDeg);
}

TEST(ClosedLoop, ActuatorRateLimit) {
  VehicleParams v = presets::torpedo_533();
  v.delta_rate_max = 0.5;
  const Model model = paper_model(v);
  auto ctl = std::make_shared<SlidingModeController>(model);
  for (double period : {0.0, 0.01}) {
    SimulationOptions opt;
    opt.t_end = 2.0;
    opt.control_period = period;
    const SimulationResult r =
        Simulator(model, ctl, ReferenceModel::from_wn_zeta(5.0, 0.7), Command::step(20 * kDeg), Perturbation{}, opt).run(deep());
    ASSERT_TRUE(r.ok());
    const double step = period > 0 ? period : 1e-3;
    double max_jump = 0.0;
    for (Eigen::Index i = 1; i < r.log.rows(); ++i)
      max_jump = std::max(max_jump, std::abs(col(r, i, column::delta_e) - col(r, i - 1, column::delta_e)));
    EXPECT_LE(max_jump, 0.5 * step * (1 + 1e-9));
    EXPECT_NEAR(max_jump, 0.5 * step, 1e-6 * step);  // the limit was active
  }
  // a rate limit without a hold or a lag cannot be honoured by a continuous law
  SimulationOptions opt = dopri_continuous(1.0);
  EXPECT_THROW(Simulator(model, ctl, ReferenceModel{}, Command{}, Perturbation{}, opt).run(deep()), std::invalid_argument);
}

TEST(ClosedLoop, ActuatorLagStepResponse) {
  // tau = 50 ms: delta_e = 0.1 (1 - exp(-(t - t_s)/tau)) after the first sample t_s >= 0.5005.
  VehicleParams v = presets::torpedo_533();
  v.actuator_tau = 0.05;
  const Model model = paper_model(v);
  auto ctl = std::make_shared<StepCommand>(0.5005, 0.1);
  SimulationOptions opt;
  opt.t_end = 1.0;
  const SimulationResult r = Simulator(model, ctl, ReferenceModel{}, Command{}, Perturbation{}, opt).run(deep());
  ASSERT_TRUE(r.ok());
  double t_s = -1.0, worst = 0.0;
  for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
    const double t = col(r, i, column::t);
    if (t_s < 0 && t >= 0.5005) t_s = t;
    const double want = t_s < 0 ? 0.0 : 0.1 * (1.0 - std::exp(-(t - t_s) / 0.05));
    worst = std::max(worst, std::abs(col(r, i, column::delta_e) - want));
  }
  EXPECT_NEAR(t_s, 0.501, 1e-9);
  EXPECT_LT(worst, 1e-9);
}

TEST(ClosedLoop, CustomControllerMatchesSmc) {
  const Model model = paper_model();
  Perturbation p;
  p.delta_f3 = 1.0;
  p.delta_g3 = 2.0;
  SimulationOptions opt;
  opt.t_end = 2.0;
  const SimulationResult a =
      Simulator(model, std::make_shared<SlidingModeController>(model), ReferenceModel{}, Command{}, p, opt).run(deep());
  const SimulationResult b = Simulator(model, std::make_shared<MySmc>(model), ReferenceModel{}, Command{}, p, opt).run(deep());
  ASSERT_EQ(a.log.rows(), b.log.rows());
  EXPECT_LT((a.log - b.log).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ClosedLoop, ControllerNeverSeesPerturbation) {
  // Plant Cy_alpha +20 %, mz_delta -10 %; the controller keeps the nominal model: its logged
  // command is the SMC law with the nominal f3_g3 at the logged state.
  VehicleParams v = presets::torpedo_533();
  v.Cy_alpha *= 1.2;
  v.mz_delta *= 0.9;
  const Model plant = paper_model(v), nominal = paper_model();
  auto ctl = std::make_shared<SlidingModeController>(nominal);
  SimulationOptions opt;
  opt.t_end = 3.0;
  const Command cmd = Command::sine(5 * kDeg, 0.2);
  const SimulationResult a = Simulator(plant, ctl, ReferenceModel{}, cmd, Perturbation{}, opt).run(deep());
  const SimulationResult b = Simulator(nominal, ctl, ReferenceModel{}, cmd, Perturbation{}, opt).run(deep());
  double ea = 0.0, eb = 0.0;
  for (Eigen::Index i = 0; i < a.log.rows(); ++i) ea = std::max(ea, std::abs(col(a, i, column::e1)));
  for (Eigen::Index i = 0; i < b.log.rows(); ++i) eb = std::max(eb, std::abs(col(b, i, column::e1)));
  EXPECT_GT(ea, 100.0 * std::max(eb, 1e-12));
  int differs = 0;
  for (Eigen::Index i = 0; i < a.log.rows(); i += 97) {
    Vector6 x;
    for (int j = 0; j < 6; ++j) x[j] = col(a, i, column::v + j);
    const double z1 = col(a, i, column::z1r), z2 = col(a, i, column::z2r);
    const double z2d = -z1 - 0.3 * z2 + col(a, i, column::theta_c);
    const double e1 = x[3] - z1, e2 = x[2] - z2, s = 5 * e1 + e2;
    auto law = [&](const Model& m) {
      const PitchChannel pc = m.f3_g3(0.0, x);
      return (z2d - pc.f3 - 5 * e2 - 8 * s - 0.01 * s / (std::abs(s) + 0.05)) / pc.g3;
    };
    const double u_nom = law(nominal), u_pert = law(plant);
    EXPECT_NEAR(col(a, i, column::delta_e_cmd), u_nom, 1e-10 * std::abs(u_nom) + 1e-14);
    differs += std::abs(u_pert - u_nom) > 1e-3 * std::abs(u_nom) + 1e-9;
  }
  EXPECT_GT(differs, 10);
}

TEST(ClosedLoop, StallStopsWithMessage) {
  VehicleParams v = presets::torpedo_533();
  v.thrust = Thrust::constant(1.0);
  const Model model = paper_model(v);
  SimulationOptions opt;
  opt.t_end = 20.0;
  const SimulationResult r =
      Simulator(model, std::make_shared<SlidingModeController>(model), ReferenceModel{}, Command{}, Perturbation{}, opt).run(deep());
  EXPECT_EQ(r.status, IntegrationStatus::StoppedBySystem);
  EXPECT_NE(r.message.find("v_min"), std::string::npos) << r.message;
  EXPECT_TRUE(r.log.allFinite());
  EXPECT_LT(col(r, r.log.rows() - 1, column::t), 6.0);
}

TEST(ClosedLoop, TumblingStopsWithMessage) {
  const Model model(presets::torpedo_533(), presets::torpedo_533_environment(), ModelOptions{});  // physical
  SimulationOptions opt;
  opt.t_end = 10.0;
  opt.omega_max = 1.0;
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -150.0, 0.0;
  // the water controller model in physical density (exit-water-model): the vehicle tumbles
  const auto law = std::make_shared<AdaptiveBacksteppingSMC>(model, AdaptiveSettings{}, ControllerModel::Water);
  const SimulationResult r = Simulator(model, law, ReferenceModel{}, Command{}, Perturbation{}, opt).run(x0);
  EXPECT_EQ(r.status, IntegrationStatus::StoppedBySystem);
  EXPECT_NE(r.message.find("omega_max"), std::string::npos) << r.message;
  EXPECT_TRUE(r.log.allFinite());
  EXPECT_LT(col(r, r.log.rows() - 1, column::t), 10.0);
}

TEST(ClosedLoop, BadClosedLoopInputsRaise) {
  const Model model = paper_model();
  auto ctl = std::make_shared<SlidingModeController>(model);
  auto make = [&](SimulationOptions o, ReferenceModel ref = {}) {
    return Simulator(model, ctl, ref, Command{}, Perturbation{}, o);
  };
  SimulationOptions o;
  o.t_end = -1.0;
  EXPECT_THROW(make(o), std::invalid_argument);
  o = SimulationOptions{};
  o.control_period = -0.01;
  EXPECT_THROW(make(o), std::invalid_argument);
  o = SimulationOptions{};
  o.control_period = 0.01;
  o.control_hold = ControlHold::Continuous;
  EXPECT_THROW(make(o), std::invalid_argument);
  EXPECT_THROW(make(SimulationOptions{}, ReferenceModel{-1.0, 0.3}), std::invalid_argument);
  EXPECT_THROW(Simulator(model, nullptr, ReferenceModel{}, Command{}, Perturbation{}, SimulationOptions{}),
               std::invalid_argument);
  o = SimulationOptions{};
  o.t_end = 0.1;
  const Simulator sim = make(o);
  Vector6 x = deep();
  x[3] = std::nan("");
  EXPECT_THROW(sim.run(x), std::invalid_argument);
  x = deep();
  x[0] = 0.1;  // below v_min
  EXPECT_THROW(sim.run(x), std::invalid_argument);
}

// LIBRARY BUG found at commit 4dc5a49 (continuous control logged the t = 0 elevator as delta_e):
// the applied elevator of a continuous law must be logged. Passes once simulator.cpp logs
// clamp(delta_cmd) for continuous control (the fix is in the working tree at the time of writing).
TEST(ClosedLoop, ContinuousControlLogsAppliedElevator) {
  const Model model = paper_model();
  Perturbation p;
  p.delta_f3 = 1.0;
  for (bool with_t_eval : {false, true}) {
    SimulationOptions opt = dopri_continuous(3.0, 1e-8, 1e-10);
    if (with_t_eval)
      for (int i = 0; i <= 30; ++i) opt.t_eval.push_back(0.1 * i);
    const SimulationResult r =
        Simulator(model, std::make_shared<SlidingModeController>(model), ReferenceModel{}, Command{}, p, opt).run(deep());
    double max_applied = 0.0;
    for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
      const double applied = std::clamp(col(r, i, column::delta_e_cmd), -30 * kDeg, 30 * kDeg);
      max_applied = std::max(max_applied, std::abs(applied));
      EXPECT_NEAR(col(r, i, column::delta_e), applied, 1e-15) << "t = " << col(r, i, column::t);
    }
    EXPECT_GT(max_applied, 0.01);
  }
}

TEST(ClosedLoop, ExitWaterModelLosesTracking) {
  // Physical density, 20 m/s, CB 150 m deep, 5 deg 0.1 Hz: water-model SMC max |e1| after 6 s
  // = 13.8 deg; scheduled 7e-5 deg.
  const Model model(presets::torpedo_533(), presets::torpedo_533_environment(), ModelOptions{});
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -150.0, 0.0;
  SimulationOptions opt;
  opt.t_end = 10.0;
  double late[2];
  for (int k = 0; k < 2; ++k) {
    auto ctl = std::make_shared<SlidingModeController>(model, SlidingModeGains{},
                                                       k == 0 ? ControllerModel::Water : ControllerModel::Scheduled);
    const SimulationResult r = Simulator(model, ctl, ReferenceModel{}, Command{}, Perturbation{}, opt).run(x0);
    ASSERT_TRUE(r.ok()) << r.message;
    late[k] = 0.0;
    for (Eigen::Index i = 0; i < r.log.rows(); ++i)
      if (col(r, i, column::t) > 6.0) late[k] = std::max(late[k], std::abs(col(r, i, column::e1)));
    bool crossed = false;
    for (const SurfaceEvent& e : r.events) crossed |= e.name == "cb_crosses_surface" && e.t > 4.8 && e.t < 5.3;
    EXPECT_TRUE(crossed);
  }
  EXPECT_GT(late[0], 5.0 * kDeg);
  EXPECT_LT(late[1], 0.1 * kDeg);
}
