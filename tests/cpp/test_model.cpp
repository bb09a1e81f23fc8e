// Model tests (docs/model.md). Mirrored by tests/python/test_model.py.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "hsuv/model.hpp"
#include "hsuv/presets.hpp"

using namespace hsuv;

namespace {

// Numerical mass-matrix solve of eq. (1) corrected (docs/model.md), written independently of
// Model's closed form.
Eigen::Vector3d numerical_body_accel(const VehicleParams& p, const Environment& env, const ModelOptions& o,
                                     const Vector6& xb, double delta_e, double sigma, double s_b,
                                     double sigma_dot) {
  const double vx = xb[0], vy = xb[1], w = xb[2], th = xb[3];
  const double v = std::hypot(vx, vy), alpha = -std::atan2(vy, vx);
  const double rho = o.density == DensityMode::Paper ? env.rho_water
                                                      : env.rho_air + sigma * (env.rho_water - env.rho_air);
  const double G = p.m * env.g, B = sigma * env.rho_water * env.g * p.V, dG = G - B;
  const double q = 0.5 * rho * v * v;
  const double wbar = v > 0 ? w * p.L / v : 0.0;
  const double chi = o.yc_inertia ? 1.0 : 0.0;
  Eigen::Matrix3d M;
  M << p.m + sigma * p.lambda11, 0, -chi * p.m * p.yc, 0, p.m + sigma * p.lambda22,
      p.m * p.xc + sigma * p.lambda26, -chi * p.m * p.yc, p.m * p.xc + sigma * p.lambda26, p.Jz + sigma * p.lambda66;
  Eigen::Matrix3d Lw;
  Lw << p.lambda11, 0, 0, 0, p.lambda22, p.lambda26, 0, p.lambda26, p.lambda66;
  Eigen::Vector3d F;
  F[0] = p.thrust.value(0.0) - q * p.S * p.Cx - dG * std::cos(th) + p.m * (vy * w + p.xc * w * w);
  F[1] = q * p.S * (p.Cy_alpha * alpha + p.Cy_delta * delta_e + p.Cy_omega * wbar) + dG * std::sin(th) -
         p.m * vx * w + chi * p.m * p.yc * w * w;
  F[2] = q * p.S * p.L * (p.mz_alpha * alpha + p.mz_delta * delta_e + p.mz_omega * wbar) +
         G * (p.yc * std::cos(th) + p.xc * std::sin(th)) - s_b * B * std::sin(th) - p.m * p.xc * vx * w -
         chi * p.m * p.yc * vy * w;
  F -= o.kappa * sigma_dot * Lw * Eigen::Vector3d(vx, vy, w);
  return M.fullPivLu().solve(F);
}

Vector6 random_public_state(std::mt19937& rng, double x0_lo, double x0_hi) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Vector6 x;
  x << 20.0 + 15.0 * (U(rng) + 1.0), 0.2 * U(rng), 0.5 * U(rng), 1.2 * U(rng),
      0.5 * (x0_lo + x0_hi) + 0.5 * (x0_hi - x0_lo) * U(rng), 5.0 * U(rng);
  return x;
}

double rel_diff(double a, double b) { return std::abs(a - b) / std::max(1.0, std::max(std::abs(a), std::abs(b))); }

}  // namespace

TEST(Model, MassMatrixSolveMatchesClosedForm) {
  std::mt19937 rng(1);
  for (const bool yc_inertia : {false, true}) {
    for (const double kappa : {0.0, 0.5, 1.0}) {
      for (const DensityMode dm : {DensityMode::Physical, DensityMode::Paper}) {
        VehicleParams p = presets::torpedo_533();
        p.yc = 0.02;
        ModelOptions o;
        o.kappa = kappa;
        o.yc_inertia = yc_inertia;
        o.density = dm;
        const Model model(p, Environment{}, o);
        double worst = 0.0;
        for (int i = 0; i < 300; ++i) {
          const Vector6 x = random_public_state(rng, -4.0, 4.0);  // many states inside the crossing
          const Vector6 xb = Model::to_body(x);
          const double delta = 0.3 * std::sin(i);
          const Kinematics k = Kinematics::of_body(xb.data());
          const Immersion im = model.immersion(x[4], x[3]);
          const Regime regime = Model::regime_of(im.sigma);
          const double sd = model.sigma_rate(k, regime);
          const Eigen::Vector3d ref = numerical_body_accel(p, Environment{}, o, xb, delta, im.sigma, im.s_b, sd);
          Vector6 xb_dot;
          PlantInput in;
          in.delta_e = delta;
          model.body_derivatives(0.0, xb.data(), in, regime, xb_dot.data());
          for (int j = 0; j < 3; ++j) worst = std::max(worst, rel_diff(xb_dot[j], ref[j]));
        }
        EXPECT_LT(worst, 1e-12) << "yc_inertia " << yc_inertia << " kappa " << kappa;
      }
    }
  }
}

TEST(Model, F3G3MatchNumericalSolve) {
  std::mt19937 rng(2);
  const Model model;
  for (int i = 0; i < 200; ++i) {
    const Vector6 x = random_public_state(rng, -160.0, 10.0);
    const PitchChannel pc = model.f3_g3(0.0, x);
    const Vector6 xb = Model::to_body(x);
    const Immersion im = model.immersion(x[4], x[3]);
    const Kinematics k = Kinematics::of_body(xb.data());
    const double sd = model.sigma_rate(k, Model::regime_of(im.sigma));
    const auto a0 = numerical_body_accel(model.vehicle(), model.environment(), model.options(), xb, 0.0, im.sigma, im.s_b, sd);
    const auto a1 = numerical_body_accel(model.vehicle(), model.environment(), model.options(), xb, 1.0, im.sigma, im.s_b, sd);
    EXPECT_NEAR(pc.f3, a0[2], 1e-10 * std::max(1.0, std::abs(a0[2])));
    EXPECT_NEAR(pc.g3, a1[2] - a0[2], 1e-10 * std::max(1.0, std::abs(a1[2] - a0[2])));
    // Lie derivatives of h = theta: L_f h = omega = f[3], L_g h = g[3] = 0 (relative degree 2).
    const auto [f, g] = model.affine(0.0, x);
    EXPECT_DOUBLE_EQ(f[3], x[2]);
    EXPECT_EQ(g[3], 0.0);
    EXPECT_NEAR(f[2], pc.f3, 1e-12 * std::max(1.0, std::abs(pc.f3)));
    EXPECT_NEAR(g[2], pc.g3, 1e-12 * std::max(1.0, std::abs(pc.g3)));
  }
}

TEST(Model, AffineFormReproducesDerivatives) {
  std::mt19937 rng(3);
  ModelOptions o;
  o.kappa = 1.0;
  const Model model(presets::torpedo_533(), Environment{}, o);
  for (int i = 0; i < 200; ++i) {
    const Vector6 x = random_public_state(rng, -4.0, 4.0);
    const double u = 0.4 * std::cos(i);
    const auto [f, g] = model.affine(0.0, x);
    const Vector6 xd = model.derivatives(0.0, x, u);
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(xd[j], f[j] + g[j] * u, 1e-11 * std::max(1.0, std::abs(xd[j])));
  }
}

TEST(Model, G3NegativeForPositiveSpeed) {
  const Model model;
  for (double v : {1.0, 20.0, 33.0, 75.0}) {
    for (double x0 : {-50.0, 0.0, 50.0}) {
      Vector6 x;
      x << v, 0.05, 0.1, 0.2, x0, 0.0;
      EXPECT_LT(model.f3_g3(0.0, x).g3, 0.0);
    }
  }
  // Computed independently for the default vehicle in water (alpha = 0): g3 = -20.2 at 20 m/s
  // and -55.1 at 33 m/s.
  Vector6 x;
  x << 20.0, 0.0, 0.0, 0.0, -50.0, 0.0;
  EXPECT_NEAR(model.f3_g3(0.0, x).g3, -20.2, 0.05);
  x[0] = 33.0;
  EXPECT_NEAR(model.f3_g3(0.0, x).g3, -55.1, 0.1);
  x[4] = 50.0;  // in air (physical density): -0.114 at 33 m/s
  EXPECT_NEAR(model.f3_g3(0.0, x).g3, -0.114, 0.002);
}

TEST(Model, RegressorReproducesF3) {
  std::mt19937 rng(4);
  VehicleParams p = presets::torpedo_533();
  p.yc = 0.01;
  const Model model(p);
  for (int i = 0; i < 200; ++i) {
    const Vector6 x = random_public_state(rng, -4.0, 4.0);
    const double f3 = model.f3_g3(0.0, x).f3;
    const double sum = model.k3(x).dot(Model::regressor(x));
    EXPECT_NEAR(f3, sum, 1e-11 * std::max(1.0, std::abs(f3)));
  }
  // The regressor form of f3 (eq. (10)), default parameters in water.
  Vector6 x;
  x << 30.0, 0.0, 0.0, 0.0, -50.0, 0.0;
  const Vector5 kw = Model(presets::torpedo_533()).k3(x);
  EXPECT_NEAR(kw[0], -3.6e-3, 0.05e-3);
  EXPECT_NEAR(kw[1], -4.04e-2, 0.005e-2);
  EXPECT_NEAR(kw[2], 0.395, 0.001);
  EXPECT_NEAR(kw[3], -3.8e-2, 0.05e-2);
  EXPECT_EQ(kw[4], 0.0);
  x[4] = 50.0;
  const Vector5 ka = Model(presets::torpedo_533()).k3(x);
  EXPECT_NEAR(ka[0], 0.0, 1e-15);
  EXPECT_NEAR(ka[3], 0.0, 1e-15);
  EXPECT_NEAR(ka[1], -8.1e-5, 0.05e-5);
  EXPECT_NEAR(ka[2], 8.1e-4, 0.05e-4);
}

// The per-medium coefficients used in water and in air (Model::make_fixed_medium) against the
// independent mass-matrix solve and against the general path of the same Model (the crossing
// regime at the same sigma; kappa = 0 so the shed-mass rate does not enter).
TEST(Model, FixedMediumFormMatchesGeneralPath) {
  std::mt19937 rng(11);
  VehicleParams p = presets::torpedo_533();
  p.yc = 0.02;  // every coefficient nonzero
  for (DensityMode density : {DensityMode::Paper, DensityMode::Physical}) {
    ModelOptions o;
    o.density = density;
    const Model model(p, Environment{}, o);
    const Environment env;
    for (const auto [sigma, regime] : {std::pair{1.0, Regime::Submerged}, std::pair{0.0, Regime::Air}}) {
      for (int i = 0; i < 200; ++i) {
        const Vector6 x = random_public_state(rng, -4.0, 4.0);
        const Vector6 xb = Model::to_body(x);
        const double u = 0.3 * std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
        const Kinematics k = Kinematics::of_body(xb.data());
        double fast[6];
        PlantInput in;
        in.delta_e = u;
        model.body_derivatives(0.0, k, in, regime, fast);
        const Eigen::Vector3d ref = numerical_body_accel(p, env, o, xb, u, sigma, 0.0, 0.0);
        const BodyAcceleration general = model.body_acceleration(0.0, k, model.medium(Immersion{sigma, 0.0}), 0.0);
        for (int j = 0; j < 3; ++j) {
          const double scale = std::max({1.0, std::abs(ref[j]), std::abs(general.drift[j])});
          EXPECT_NEAR(fast[j], ref[j], 1e-13 * scale) << j << " sigma " << sigma;
          EXPECT_NEAR(fast[j], general.drift[j] + general.control[j] * u, 1e-13 * scale) << j << " sigma " << sigma;
        }
        const PitchChannel pf = model.pitch_channel(0.0, k, Immersion{sigma, 0.0}, regime);
        const PitchChannel pg = model.pitch_channel(0.0, k, Immersion{sigma, 0.0}, Regime::Crossing);
        EXPECT_NEAR(pf.f3, pg.f3, 1e-13 * std::max(1.0, std::abs(pg.f3)));
        EXPECT_NEAR(pf.g3, pg.g3, 1e-13 * std::abs(pg.g3));
        EXPECT_NE(pf.g3, 0.0);
      }
    }
  }
}

TEST(Model, FreeFallDoesNotSpin) {
  // No fluid: lambda = 0, rho = 0, V = 0, T = 0. A free rigid body must not start to spin
  // (this holds only with the corrected +DeltaG sin(theta), erratum E1).
  for (const bool yc_inertia : {false, true}) {
    VehicleParams p = presets::torpedo_533();
    p.lambda11 = p.lambda22 = p.lambda26 = p.lambda66 = 0.0;
    p.V = 0.0;
    p.thrust = Thrust::constant(0.0);
    p.xc = 0.2;
    p.yc = yc_inertia ? 0.05 : 0.0;
    Environment env;
    env.rho_air = 0.0;
    env.rho_water = 1e-30;  // must be > 0; negligible
    ModelOptions o;
    o.yc_inertia = yc_inertia;
    const Model model(p, env, o);
    for (double th : {0.3, 1.0, 2.5, -0.7}) {
      Vector6 xb;
      xb << 10.0, 0.0, 0.0, th, 5.0, 0.0;
      Vector6 d;
      model.body_derivatives(0.0, xb.data(), PlantInput{}, Regime::Air, d.data());
      EXPECT_NEAR(d[2], 0.0, 1e-12) << "theta " << th;
      // Ballistic: the CG accelerates at -g along x0 (ground), i.e. R(theta) nu_dot = (-g, 0)
      // for omega = 0 at the CG offset.
      const double ax = d[0] * std::cos(th) - d[1] * std::sin(th);
      const double ay = d[0] * std::sin(th) + d[1] * std::cos(th);
      EXPECT_NEAR(ax, -env.g, 1e-12);
      EXPECT_NEAR(ay, 0.0, 1e-12);
    }
  }
}

TEST(Model, WettedFractionThroughVerticalExit) {
  const Model model;
  const double L = model.vehicle().L;
  double prev = 2.0;
  for (double x0 = -5.0; x0 <= 5.0; x0 += 0.01) {
    const Immersion im = model.immersion(x0, 0.1);
    EXPECT_LE(im.sigma, prev + 1e-15);
    prev = im.sigma;
  }
  EXPECT_EQ(model.immersion(-L, 0.0).sigma, 1.0);
  EXPECT_EQ(model.immersion(L, 0.0).sigma, 0.0);
  EXPECT_DOUBLE_EQ(model.immersion(0.0, 0.0).sigma, 0.5);
  EXPECT_DOUBLE_EQ(model.immersion(0.0, 0.0).s_b, -L / 4);   // wetted half is aft
  EXPECT_DOUBLE_EQ(model.immersion(0.0, kPi).s_b, L / 4);    // tail-first: wetted half ahead
  // After the tail leaves: buoyancy and added mass exactly zero.
  const Medium air = model.medium(model.immersion(3.01, 0.0));
  EXPECT_EQ(air.B, 0.0);
  EXPECT_EQ(air.lambda11, 0.0);
  EXPECT_EQ(air.lambda22, 0.0);
  EXPECT_EQ(air.lambda26, 0.0);
  EXPECT_EQ(air.lambda66, 0.0);
  EXPECT_DOUBLE_EQ(air.rho, model.environment().rho_air);
}

TEST(Model, CrossingRegimeIsTheUnclippedFormula) {
  const Model model;
  Vector6 xb;
  xb << 30.0, 0.0, 0.0, 0.1, 0.0, 0.0;
  for (double x0 : {-2.0, 0.0, 1.5}) {  // inside the crossing: the same as the clipped sigma
    xb[4] = x0;
    const Kinematics k = Kinematics::of_body(xb.data());
    EXPECT_DOUBLE_EQ(model.immersion(k, Regime::Crossing).sigma, model.immersion(x0, 0.1).sigma);
  }
  xb[4] = -3.2;  // just before the nose event: the crossing formula continues smoothly above 1
  const Kinematics k = Kinematics::of_body(xb.data());
  EXPECT_GT(model.immersion(k, Regime::Crossing).sigma, 1.0);
  EXPECT_NE(model.sigma_rate(k, Regime::Crossing), 0.0);
  EXPECT_EQ(model.sigma_rate(k, Regime::Submerged), 0.0);
  EXPECT_EQ(model.immersion(k, Regime::Submerged).sigma, 1.0);
  EXPECT_EQ(model.immersion(k, Regime::Air).sigma, 0.0);
}

TEST(Model, SigmaRateMatchesFiniteDifference) {
  const Model model;
  Vector6 xb;
  xb << 30.0, -1.0, 0.3, 0.4, 0.5, 0.0;
  Vector6 d;
  model.body_derivatives(0.0, xb.data(), PlantInput{}, Regime::Crossing, d.data());
  const Kinematics k = Kinematics::of_body(xb.data());
  const double s_rate = model.sigma_rate(k, Regime::Crossing);
  const double h = 1e-6;
  const double sp = model.immersion(xb[4] + h * d[4], xb[3] + h * d[3]).sigma;
  const double sm = model.immersion(xb[4] - h * d[4], xb[3] - h * d[3]).sigma;
  EXPECT_NEAR(s_rate, (sp - sm) / (2 * h), 1e-6);
}

TEST(Model, SwitchJumpConservesGeneralisedMomentum) {
  ModelOptions o;
  o.exit_model = ExitModel::Switch;
  o.kappa = 1.0;
  const Model model(presets::torpedo_533(), Environment{}, o);
  const VehicleParams& p = model.vehicle();
  Vector6 xb;
  xb << 33.0, -0.5, 0.2, 0.05, 0.0, 0.0;
  Vector6 xa = xb;
  model.apply_switch_jump(xa.data(), true);
  Eigen::Matrix3d Mw, Ma;
  Mw << p.m + p.lambda11, 0, 0, 0, p.m + p.lambda22, p.m * p.xc + p.lambda26, 0, p.m * p.xc + p.lambda26, p.Jz + p.lambda66;
  Ma << p.m, 0, 0, 0, p.m, p.m * p.xc, 0, p.m * p.xc, p.Jz;
  const Eigen::Vector3d pw = Mw * xb.head<3>(), pa = Ma * xa.head<3>();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(pa[i], pw[i], 1e-10 * pw.norm());
  // kappa = 0: the velocities are kept.
  const Model keep(presets::torpedo_533(), Environment{}, ModelOptions{ExitModel::Switch, DensityMode::Physical, 0.0, false});
  Vector6 xk = xb;
  keep.apply_switch_jump(xk.data(), true);
  EXPECT_EQ((xk - xb).norm(), 0.0);
  // Re-entry undoes the exit jump.
  model.apply_switch_jump(xa.data(), false);
  EXPECT_NEAR((xa - xb).norm(), 0.0, 1e-10);
}

TEST(Model, NpsAuv2PitchEigenvaluesScaleWithSpeed) {
  // Linearised (v_y, omega) dynamics about straight flight, gravity neglected: all entries are
  // proportional to the speed, so the eigenvalues are too (about -6.1, -8.7 at 20 m/s).
  Environment env = presets::nps_auv2_environment();
  env.g = 1e-12;
  const Model model(presets::nps_auv2(), env);
  auto eigen_at = [&](double U) {
    Eigen::Matrix2d A;
    const double h = 1e-6;
    for (int j = 0; j < 2; ++j) {
      Vector6 xp, xm;
      xp << U, 0.0, 0.0, kPi / 2, -100.0, 0.0;
      xm = xp;
      xp[1 + j] += h;
      xm[1 + j] -= h;
      Vector6 dp, dm;
      model.body_derivatives(0.0, xp.data(), PlantInput{}, Regime::Submerged, dp.data());
      model.body_derivatives(0.0, xm.data(), PlantInput{}, Regime::Submerged, dm.data());
      A(0, j) = (dp[1] - dm[1]) / (2 * h);
      A(1, j) = (dp[2] - dm[2]) / (2 * h);
    }
    Eigen::Vector2d ev = A.eigenvalues().real();
    std::sort(ev.data(), ev.data() + 2);
    return ev;
  };
  const Eigen::Vector2d e20 = eigen_at(20.0), e30 = eigen_at(30.0), e10 = eigen_at(10.0);
  EXPECT_NEAR(e20[0], -8.7, 0.15);
  EXPECT_NEAR(e20[1], -6.1, 0.15);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(e30[i] / e20[i], 1.5, 1e-5);
    EXPECT_NEAR(e10[i] / e20[i], 0.5, 1e-5);
  }
}

TEST(Params, ValidationNamesTheField) {
  auto expect_message = [](auto&& fn, const std::string& needle) {
    try {
      fn();
      ADD_FAILURE() << "no exception, expected one mentioning " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_message([] { VehicleParams p; p.m = -1; p.validate(); }, "VehicleParams.m must be > 0");
  expect_message([] { VehicleParams p; p.L = 0; p.validate(); }, "VehicleParams.L");
  expect_message([] { VehicleParams p; p.S = std::nan(""); p.validate(); }, "VehicleParams.S must be finite");
  expect_message([] { VehicleParams p; p.lambda26 = 1e6; p.validate(); }, "VehicleParams.lambda26");
  expect_message([] { Environment e; e.rho_air = 2000; e.validate(); }, "Environment.rho_air");
  expect_message([] { ModelOptions o; o.kappa = 2; o.validate(); }, "ModelOptions.kappa");
  expect_message([] { Thrust::table({0.0, 0.0}, {1.0, 2.0}); }, "Thrust.times[1]");
  expect_message([] { Model m; m.derivatives(0.0, Vector6::Constant(std::nan("")), 0.0); }, "x[0]");
}

TEST(Params, PresetsMatchSpec) {
  const VehicleParams t = presets::torpedo_533();
  EXPECT_NEAR(t.S, 0.22312, 1e-5);
  EXPECT_NEAR(t.V, 1.13793, 1e-5);
  EXPECT_NEAR(t.m * 9.80665, 15690.6, 0.1);
  EXPECT_NEAR(1025.0 * 9.80665 * t.V, 11438.2, 0.1);
  EXPECT_NEAR(t.thrust.value(3.0), 29419.95, 1e-6);
  const VehicleParams n = presets::nps_auv2();
  EXPECT_NEAR(n.V * 1000.0 * 9.8, n.m * 9.8, 1e-9);  // neutrally buoyant in its environment
  const VehicleParams r = presets::remus100();
  const Environment re = presets::remus100_environment();
  EXPECT_NEAR(re.rho_water * re.g * r.V - r.m * re.g, 3.34, 1e-9);
  EXPECT_NO_THROW(t.validate());
  EXPECT_NO_THROW(n.validate());
  EXPECT_NO_THROW(r.validate());
}

TEST(Params, ThrustProfiles) {
  EXPECT_DOUBLE_EQ(Thrust::ramp(100.0, 3.0).value(2.0), 106.0);
  const Thrust tab = Thrust::table({0.0, 1.0, 3.0}, {0.0, 10.0, 30.0});
  EXPECT_DOUBLE_EQ(tab.value(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(tab.value(0.5), 5.0);
  EXPECT_DOUBLE_EQ(tab.value(2.0), 20.0);
  EXPECT_DOUBLE_EQ(tab.value(9.0), 30.0);
}
