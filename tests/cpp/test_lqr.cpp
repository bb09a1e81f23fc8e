// The gain-scheduled LQR: its Riccati solution against the equation itself and against a hand
// computation, its closed loop, the schedule's interpolation, the law through the water exit in
// physical density, the lanes engine against the scalar path bit for bit, and bad settings.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>

#include "engine_parity.hpp"
#include "hsuv/batch.hpp"
#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/scenario.hpp"

using namespace hsuv;

namespace {

Eigen::Matrix2d care_residual(const LqrDesignPoint& d, double q_theta, double q_omega, double r) {
  Eigen::Matrix2d A, Q;
  A << 0.0, 1.0, d.a21, d.a22;
  Q << q_theta, 0.0, 0.0, q_omega;
  const Eigen::Vector2d B(0.0, d.b2);
  return A.transpose() * d.P + d.P * A - d.P * B * B.transpose() * d.P / r + Q;
}

ScenarioConfig physical_exit() {
  ScenarioConfig c = scenarios::paper_fig2();
  c.model.density = DensityMode::Physical;
  c.controller.kind = ControllerKind::Lqr;
  c.controller.model = ControllerModel::Scheduled;
  return c;
}

ControlInput input_at(const Vector6& xb, const Model& m) {
  ControlInput in;
  in.t = 0.0;
  in.x = xb;
  in.kin = Kinematics::of_body(xb.data());
  in.regime = m.regime_of(xb[4], xb[3]);
  in.z1r = xb[3];
  in.z2r = xb[2];
  in.z2r_dot = 0.0;
  return in;
}

}  // namespace

TEST(Lqr, DoubleIntegratorMatchesTheHandSolution) {
  // A = [[0, 1], [0, 0]], B = [0, 1], Q = diag(q, 0), r = 1: K = [sqrt(q), sqrt(2 sqrt(q))].
  const double q = 16.0;
  const LqrDesignPoint d = solve_pitch_lqr(0.0, 0.0, 1.0, q, 0.0, 1.0);
  EXPECT_NEAR(d.K[0], 4.0, 1e-14);
  EXPECT_NEAR(d.K[1], std::sqrt(8.0), 1e-14);
  EXPECT_NEAR(d.P(0, 0), std::sqrt(8.0) * 4.0, 1e-13);  // p1 = sqrt(q) sqrt(2 sqrt(q))
  EXPECT_NEAR(d.P(1, 1), std::sqrt(8.0), 1e-14);
}

TEST(Lqr, RiccatiResidualAndClosedLoopPoles) {
  // Unstable and stable pitch channels, authority of either sign and of the air's magnitude.
  const double cases[][3] = {{3.0, -0.5, -40.0}, {-2.0, -1.5, -40.0}, {0.8, 0.2, 2.5}, {1.2, -0.05, -0.05}};
  for (const auto& c : cases) {
    const double q_theta = 400.0, q_omega = 4.0, r = 1.0;
    const LqrDesignPoint d = solve_pitch_lqr(c[0], c[1], c[2], q_theta, q_omega, r);
    const Eigen::Matrix2d res = care_residual(d, q_theta, q_omega, r);
    EXPECT_LT(res.cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, d.P.cwiseAbs().maxCoeff())) << c[0] << " " << c[2];
    Eigen::Matrix2d A;
    A << 0.0, 1.0, c[0], c[1];
    const Eigen::Vector2d B(0.0, c[2]);
    const Eigen::Matrix2d Acl = A - B * d.K;
    // The law's stiffness and damping are A - BK's characteristic polynomial s^2 + damping s + stiffness.
    EXPECT_NEAR(-Acl(1, 0), d.stiffness, 1e-9 * d.stiffness);
    EXPECT_NEAR(-Acl(1, 1), d.damping, 1e-9 * d.damping);
    const auto poles = Acl.eigenvalues();
    for (int i = 0; i < 2; ++i) EXPECT_LT(poles[i].real(), 0.0);
    EXPECT_GT(d.P.determinant(), 0.0);
    EXPECT_GT(d.P(0, 0), 0.0);
  }
}

TEST(Lqr, NoAuthorityIsRefused) {
  EXPECT_THROW(solve_pitch_lqr(1.0, 0.0, 0.0, 1.0, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(solve_pitch_lqr(1.0, 0.0, 1.0, 1.0, 1.0, 0.0), std::invalid_argument);
}

TEST(Lqr, DesignUsesTheModelsLinearisation) {
  const ScenarioConfig c = physical_exit();
  const auto ctrl = make_controller(c);
  const auto& lqr = dynamic_cast<const GainScheduledLqr&>(*ctrl);
  const Model& m = lqr.model();
  const LqrSettings& s = lqr.settings();
  for (const LqrDesignPoint& d : lqr.design()) {
    const Regime regime = Model::regime_of(d.sigma);
    Vector6 xb;
    xb << s.design_speed, 0.0, 0.0, s.design_theta, m.environment().x_s - (d.sigma - 0.5) * m.vehicle().L, 0.0;
    const Kinematics k = Kinematics::of_body(xb.data());
    EXPECT_NEAR(m.immersion(k, regime).sigma, d.sigma, 1e-12);
    // b2 = g3 and the derivatives of omega_dot by central differences of the model itself.
    const PitchChannel pc = m.pitch_channel(0.0, k, m.immersion(k, regime), regime);
    EXPECT_NEAR(d.b2, pc.g3, 1e-9 * std::abs(pc.g3));
    auto omega_dot = [&](int j, double h) {
      Vector6 x = xb;
      x[j] += h;
      const Kinematics kj = Kinematics::of_body(x.data());
      const PitchChannel p = m.pitch_channel(0.0, kj, m.immersion(kj, regime), regime);
      return p.f3 + p.g3 * d.delta_trim;
    };
    const double h = 1e-6;
    EXPECT_NEAR(d.a21, (omega_dot(3, h) - omega_dot(3, -h)) / (2 * h), 1e-5 * (1.0 + std::abs(d.a21)));
    EXPECT_NEAR(d.a22, (omega_dot(2, h) - omega_dot(2, -h)) / (2 * h), 1e-5 * (1.0 + std::abs(d.a22)));
  }
  // In air the fin has ~1/840 of its authority: the LQR asks for a much softer closed loop.
  EXPECT_LT(lqr.design()[2].stiffness, 0.1 * lqr.design()[0].stiffness);
}

TEST(Lqr, GainsInterpolateOnTheWettedFraction) {
  const ScenarioConfig c = physical_exit();
  const auto ctrl = make_controller(c);
  const auto& lqr = dynamic_cast<const GainScheduledLqr&>(*ctrl);
  const Model& m = lqr.model();
  const auto& d = lqr.design();
  const double L = m.vehicle().L;
  // The commanded elevator at zero error and z2r_dot = 0 is -f3h / g3h; at e1 != 0 the stiffness
  // k_theta(sigma) adds -k_theta e1 / g3h: recover k_theta from two commands.
  auto stiffness_at = [&](double sigma) {
    Vector6 xb;
    xb << 20.0, 0.0, 0.0, 0.0, -(sigma - 0.5) * L, 0.0;
    ControlInput in = input_at(xb, m);
    const double g3 = lqr.pitch_channel(in).g3;
    EXPECT_NEAR(lqr.scheduled_sigma(in), std::clamp(sigma, 0.0, 1.0), 1e-12);
    const double u0 = lqr.evaluate(in, nullptr, nullptr).delta_cmd;
    in.z1r = xb[3] - 1e-3;  // e1 = 1e-3
    const double u1 = lqr.evaluate(in, nullptr, nullptr).delta_cmd;
    return -(u1 - u0) * g3 / 1e-3;
  };
  EXPECT_NEAR(stiffness_at(1.0), d[0].stiffness, 1e-6 * d[0].stiffness);
  EXPECT_NEAR(stiffness_at(0.5), d[1].stiffness, 1e-6 * d[1].stiffness);
  EXPECT_NEAR(stiffness_at(0.0), d[2].stiffness, 1e-6 * d[2].stiffness + 1e-9);
  EXPECT_NEAR(stiffness_at(0.75), 0.5 * (d[0].stiffness + d[1].stiffness), 1e-6 * d[0].stiffness);
  EXPECT_NEAR(stiffness_at(0.1), 0.2 * d[1].stiffness + 0.8 * d[2].stiffness, 1e-6 * d[1].stiffness);
  // The water controller model schedules nothing: sigma_hat = 1 throughout.
  ScenarioConfig w = c;
  w.controller.model = ControllerModel::Water;
  const auto water = make_controller(w);
  Vector6 xb;
  xb << 20.0, 0.0, 0.0, 0.0, 0.4 * L, 0.0;  // in air
  EXPECT_EQ(dynamic_cast<const GainScheduledLqr&>(*water).scheduled_sigma(input_at(xb, m)), 1.0);
}

TEST(Lqr, TracksThePaperScenarioThroughTheExitInPhysicalDensity) {
  const ScenarioConfig c = physical_exit();
  const SimulationResult r = run_for_metrics(c);
  ASSERT_EQ(r.status, IntegrationStatus::Success) << r.message;
  const Verdict v = judge(r.metrics, r.message, c);
  EXPECT_EQ(v.kind, VerdictKind::Tracked) << v.reason;
  EXPECT_TRUE(std::isfinite(r.metrics.exit_time));
  EXPECT_LT(r.metrics.max_e1_before, 0.1 * kDegree);
  EXPECT_LT(r.metrics.max_e1, 2.0 * kDegree);
}

TEST(Lqr, LanesEngineEqualsScalarBitForBit) {
  ScenarioConfig c = physical_exit();
  const std::vector<std::string> names = {"controller.q_theta", "controller.r", "plant.mz_alpha"};
  const int n = 12;
  RowMatrix v(n, 3);
  for (int i = 0; i < n; ++i) {
    v(i, 0) = 100.0 + 50.0 * i;
    v(i, 1) = 0.5 + 0.25 * (i % 4);
    v(i, 2) = get_parameter(c, "plant.mz_alpha") * (0.9 + 0.02 * i);
  }
  const auto r = hsuv::testing::expect_engines_bit_identical(c, names, v, 2, "lqr scheduled");
  for (Eigen::Index i = 0; i < n; ++i) EXPECT_EQ(r.scalar.status[i], 0) << r.scalar.messages[i];
  c.controller.model = ControllerModel::Water;
  hsuv::testing::expect_engines_bit_identical(c, names, v, 1, "lqr water");
}

TEST(Lqr, BadSettingsAreRefused) {
  const auto ctrl = make_controller(physical_exit());
  const Model m = dynamic_cast<const GainScheduledLqr&>(*ctrl).model();
  auto refused = [&](auto edit) {
    LqrSettings s;
    edit(s);
    EXPECT_THROW(GainScheduledLqr(m, s, ControllerModel::Scheduled), std::invalid_argument);
  };
  refused([](LqrSettings& s) { s.r = 0.0; });
  refused([](LqrSettings& s) { s.r = -1.0; });
  refused([](LqrSettings& s) { s.q_theta = -1.0; });
  refused([](LqrSettings& s) { s.q_theta = 0.0; });
  refused([](LqrSettings& s) { s.q_omega = -1.0; });
  refused([](LqrSettings& s) { s.schedule = Eigen::Vector3d(1.2, 0.5, 0.0); });
  refused([](LqrSettings& s) { s.schedule = Eigen::Vector3d(1.0, 0.5, -0.1); });
  refused([](LqrSettings& s) { s.schedule = Eigen::Vector3d(0.0, 0.5, 1.0); });
  refused([](LqrSettings& s) { s.schedule = Eigen::Vector3d(1.0, 0.5, 0.5); });
  refused([](LqrSettings& s) { s.design_speed = 0.0; });
  refused([](LqrSettings& s) { s.design_theta = 0.5 * kPi; });
  // Paper density holds the density at rho_water: nothing to schedule on.
  ScenarioConfig paper = scenarios::paper_fig2();
  paper.controller.kind = ControllerKind::Lqr;
  paper.controller.model = ControllerModel::Scheduled;
  EXPECT_THROW(make_controller(paper), std::invalid_argument);
  paper.controller.model = ControllerModel::Auto;  // water in paper density
  EXPECT_NO_THROW(make_controller(paper));
}
