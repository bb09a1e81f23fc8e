// Density-scaled perturbations: every hydrodynamic term (Delta f3, Delta g3 u, Delta k3 . d and
// phi(t) dbar) scales with rho(sigma)/rho_water, checked against a hand computation in water,
// mid-crossing and in air; the lanes kernel gives the same result as the scalar path.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "hsuv/batch.hpp"
#include "hsuv/perturbation.hpp"
#include "hsuv/scenario.hpp"
#include "engine_parity.hpp"

using namespace hsuv;

namespace {

Perturbation all_terms() {
  Perturbation p;
  p.delta_f3 = 0.7;
  p.delta_g3 = -1.3;
  p.delta_k3 << 0.01, -0.02, 0.08, 0.004, -0.5;
  p.phi_amplitude = 2.0;
  p.phi_omega = 1.5;
  p.density_scaled = true;
  return p;
}

/// The perturbation's pitch acceleration written out term by term, without the density factor.
double unscaled_by_hand(const Perturbation& p, double t, const Kinematics& k, double u) {
  const Vector5 d = Model::regressor(k);
  double sum_k3 = 0.0, dbar = 0.0;
  for (int j = 0; j < 5; ++j) {
    sum_k3 += p.delta_k3[j] * d[j];
    dbar += p.phi_weights[j] * d[j] / p.phi_scale[j];
  }
  return p.delta_f3 + p.delta_g3 * u + sum_k3 + p.phi_amplitude * std::sin(p.phi_omega * t) * dbar;
}

}  // namespace

TEST(Perturbation, EveryTermScalesWithTheDensityInWaterMidCrossingAndAir) {
  const Environment env;  // rho_water 1025, rho_air 1.225
  ModelOptions mo;
  mo.density = DensityMode::Physical;
  mo.exit_model = ExitModel::WettedLength;
  const Model plant(VehicleParams{}, env, mo);
  const double L = plant.vehicle().L;
  const Perturbation p = all_terms();
  const double t = 0.4, u = 0.1;
  // Vertical exit (theta = 0): the wetted fraction is the submerged share of the length,
  // sigma = (x_s - (x0 - L/2)) / L, and rho = rho_air + sigma (rho_water - rho_air).
  struct Case {
    const char* name;
    double x0, sigma;
  };
  const Case cases[] = {{"water", -10.0, 1.0}, {"mid-crossing", -0.25 * L, 0.75}, {"air", 10.0, 0.0}};
  for (const Case& c : cases) {
    Vector6 x;
    x << 20.0, 0.05, 0.2, 0.0, c.x0, 0.0;
    const Vector6 xb = Model::to_body(x);
    const Kinematics k = Kinematics::of_body(xb.data());
    const double rho = env.rho_air + c.sigma * (env.rho_water - env.rho_air);
    const double r_hand = rho / env.rho_water;
    // the ratio the simulator passes (the plant's medium at this state)
    const Immersion im = plant.immersion(k, plant.regime_of(x[4], x[3]));
    const double r = plant.medium(im).rho / env.rho_water;
    EXPECT_NEAR(r, r_hand, 1e-14) << c.name;
    const double expected = r_hand * unscaled_by_hand(p, t, k, u);
    const PlantInput out = p.apply(t, k, r, u);
    EXPECT_NEAR(out.pitch_accel, expected, 1e-13 * (1.0 + std::abs(expected))) << c.name;
    EXPECT_EQ(out.delta_e, u);
    if (c.sigma == 0.0) {
      // in air only the air's density is left: each term is ~1/840 of its water size
      EXPECT_LT(std::abs(out.pitch_accel), 2e-3 * std::abs(unscaled_by_hand(p, t, k, u)) + 1e-15) << c.name;
    }
    // density_scaled off: the terms act as given, in any medium
    Perturbation q = p;
    q.density_scaled = false;
    EXPECT_NEAR(q.apply(t, k, r, u).pitch_accel, unscaled_by_hand(p, t, k, u), 1e-13) << c.name;
  }
}

TEST(Perturbation, TheMomentIsNotAHydrodynamicTermAndIsNotScaled) {
  Perturbation p;
  p.moment_bias = 150.0;
  p.density_scaled = true;
  Vector6 x;
  x << 20.0, 0.0, 0.0, 0.0, 10.0, 0.0;
  const Vector6 xb = Model::to_body(x);
  const Kinematics k = Kinematics::of_body(xb.data());
  EXPECT_EQ(p.apply(0.0, k, 1.2e-3, 0.0).moment, 150.0);
}

TEST(Perturbation, LanesKernelScalesLikeTheScalarPath) {
  // Physical density, the structured terms through the crossing and in air.
  ScenarioConfig c = scenarios::paper_fig3();
  c.model.density = DensityMode::Physical;
  c.controller.model = ControllerModel::Auto;
  c.perturbation.delta_k3 << -0.0007, -0.008, 0.08, -0.0076, 0.0;
  c.perturbation.phi_amplitude = 1.0;
  c.options.t_end = 9.0;
  const std::vector<std::string> names = {"perturbation.delta_k3_3", "perturbation.phi_amplitude"};
  RowMatrix v(6, 2);
  for (int i = 0; i < 6; ++i) {
    v(i, 0) = 0.02 * (i + 1);
    v(i, 1) = 0.5 * i;
  }
  const auto r = hsuv::testing::expect_engines_bit_identical(c, names, v);
  const BatchResult& s = r.scalar;
  for (Eigen::Index i = 0; i < v.rows(); ++i) EXPECT_EQ(s.status[i], 0) << i;
  // and the scaled errors leave the run tracking (a few degrees, as paper-fig3-physical): the
  // crossing and the air do not tumble
  const std::vector<std::string> names_m = Metrics::names();
  const auto col = std::find(names_m.begin(), names_m.end(), "max_e1") - names_m.begin();
  for (Eigen::Index i = 0; i < v.rows(); ++i) EXPECT_LT(s.metrics(i, col), 10.0 * kDegree) << i;
}
