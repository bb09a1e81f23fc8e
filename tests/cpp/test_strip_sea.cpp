// The strip exit model in a moving sea (docs/model.md, Strip theory and Waves): each section
// against its local surface. A long wave frozen at an instant is the still-water model at the
// local elevation to the order of the slope; the buoyancy and its moment against the cut
// cylinder integrated under the true surface; the rates against finite differences; a sea of
// zero height is the still run bit for bit; the hull's and the fins' events sit on the moving
// surface; the line-body limit against the wetted_length model in the sea.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "hsuv/model.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/scenario.hpp"
#include "hsuv/sea.hpp"
#include "sea_states.hpp"

using namespace hsuv;
using hsuv::testing::jonswap;
using hsuv::testing::regular;

namespace {

ModelOptions strip_options(int n, bool line_body = false) {
  ModelOptions o;
  o.exit_model = ExitModel::Strip;
  o.strip_sections = n;
  o.strip_line_body = line_body;
  return o;
}

Environment with_sea(const SeaState& sea) {
  Environment e;
  e.sea = sea;
  return e;
}

/// A cylinder: V = pi r^2 L (its buoyancy is the circle sections' by construction).
VehicleParams cylinder() {
  VehicleParams v = presets::torpedo_533();
  v.V = M_PI * 0.25 * v.d * v.d * v.L;
  return v;
}

/// A body state in the crossing against the sea at t (|sin theta| >= smin: the section circles
/// cut by the surface once).
void crossing_state(std::mt19937_64& gen, const Model& m, double t, double smin, double* xb, double y_range = 20.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (;;) {
    const double v = 10.0 + 30.0 * std::abs(u(gen)), alpha = 0.2 * u(gen);
    xb[0] = v * std::cos(alpha);
    xb[1] = -v * std::sin(alpha);
    xb[2] = 1.5 * u(gen);
    xb[3] = 1.4 * u(gen) + (u(gen) > 0.8 ? M_PI : 0.0);
    xb[5] = y_range * u(gen);
    xb[4] = 3.0 * u(gen) + m.sea().surface(xb[5], t).eta;
    if (std::abs(std::sin(xb[3])) < smin) continue;
    if (m.regime_at(t, xb) == Regime::Crossing) return;
  }
}

// --- the cut cylinder under the true surface, by quadrature -----------------------------------
// A point of the section at axial s and body-lateral r is at height x0 + s cos - r sin and
// horizontal position y0 + s sin + r cos; per s the chord where the height meets the surface
// x_s + eta(y, t) is found by bisection on r (one crossing: |sin| well above the slope), and the
// segment's area and lateral first moment are closed forms.
struct CylinderSums {
  double volume, moment;  // submerged volume [m^3] and the buoyancy moment per rho g [m^4]
};
CylinderSums cut_cylinder(const Sea& sea, double x_s, double L, double R, const double* xb, double t, int n = 2000) {
  const double c = std::cos(xb[3]), sn = std::sin(xb[3]);
  const double gx[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)}, gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double h = L / n;
  double V = 0.0, M = 0.0;
  for (int i = 0; i < n; ++i)
    for (int g = 0; g < 3; ++g) {
      const double s = -0.5 * L + (i + 0.5) * h + 0.5 * h * gx[g];
      // F(r) < 0: below the surface
      auto F = [&](double r) { return xb[4] + s * c - r * sn - x_s - sea.surface(xb[5] + s * sn + r * c, t).eta; };
      const double F_lo = F(-R), F_hi = F(R);
      double A, Q;
      if (F_lo < 0.0 && F_hi < 0.0) {
        A = M_PI * R * R, Q = 0.0;
      } else if (F_lo >= 0.0 && F_hi >= 0.0) {
        A = 0.0, Q = 0.0;
      } else {
        double a = -R, b = R;
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (a + b);
          if ((F(mid) < 0.0) == (F_lo < 0.0)) a = mid; else b = mid;
        }
        const double r_star = 0.5 * (a + b), q = R * R - r_star * r_star;
        // the submerged side: r > r* when F falls with r, else r < r*
        const double u = F_hi < 0.0 ? -r_star / R : r_star / R;
        A = R * R * (std::acos(-u) + u * std::sqrt(1.0 - u * u));
        Q = (F_hi < 0.0 ? 1.0 : -1.0) * 2.0 / 3.0 * q * std::sqrt(q);
      }
      const double w = 0.5 * h * gw[g];
      V += w * A;
      M += w * (-(s * sn) * A - c * Q);  // M_z of a vertical force at (s, r): -(s sin + r cos) F
    }
  return {V, M};
}

double max_abs(double a, double b) { return std::max(std::abs(a), std::abs(b)); }

}  // namespace

// A wave a hundred times longer than the hull, frozen at an instant, is nearly the plane at the
// elevation under the CB: the sections' immersion differs from the still-water one at
// x_s + eta(y0) by the surface's change along the hull, first order in the slope (a wave of the
// same height four times as long: a quarter of the slope, a quarter of the difference).
TEST(StripSea, LongWaveIsThePlaneAtTheLocalElevationToTheOrderOfTheSlope) {
  const VehicleParams veh = presets::torpedo_533();
  // frozen at t = 0 with the hull at y0 = 0 on a zero up-crossing (phase pi/2: eta = 0, the
  // steepest slope, no curvature under the CB)
  const Model m20(veh, with_sea(regular(2.0, 20.0, 0.5 * M_PI)), strip_options(24));
  const Model m40(veh, with_sea(regular(2.0, 40.0, 0.5 * M_PI)), strip_options(24));
  const Model* models[2] = {&m20, &m40};
  double sum[2] = {0.0, 0.0}, worst = 0.0;
  std::mt19937_64 gen(5);
  for (int trial = 0; trial < 300; ++trial) {
    const double t = 0.0;
    double xb[6];
    // in the crossing in both seas; the tilt's share m cos / sin small, and no share steeper
    // than 1 / (0.3 h) in height
    do crossing_state(gen, m20, t, 0.3, xb, 0.0);
    while (m40.regime_at(t, xb) != Regime::Crossing || std::abs(std::cos(xb[3])) < 0.3);
    const Kinematics k = Kinematics::of_body(xb);
    for (int w = 0; w < 2; ++w) {
      const Model& m = *models[w];
      const ImmersionT<double> a = m.immersion_at(t, k, Regime::Crossing);
      const double eta = m.sea().surface(xb[5], t).eta;
      const ImmersionT<double> b = physics::strip_immersion(m.strip_hull(), m.environment().x_s + eta, k);
      const double e[5] = {std::abs(a.sigma - b.sigma), std::abs(a.arm_axial - b.arm_axial) / veh.L,
                           std::abs(a.arm_lateral - b.arm_lateral) / veh.d,
                           std::abs(a.lambda66 - b.lambda66) / veh.lambda66, std::abs(a.sigma_fin - b.sigma_fin)};
      for (double x : e) sum[w] += x;
      // the fins' share is the most sensitive: the surface moves by up to slope |fin_end sin|
      // between the CB and the fins, against their chord's height fin_chord |cos|
      const double fin_end = std::abs(veh.fin_station) + 0.5 * veh.fin_chord;
      const double fin_bound = m.sea().max_slope() * fin_end * std::abs(k.sin_theta) / (veh.fin_chord * std::abs(k.cos_theta));
      EXPECT_LE(e[4], 1.05 * fin_bound) << trial;
      worst = std::max(worst, e[4] / fin_bound);
    }
  }
  EXPECT_GT(worst, 0.3);  // the bound is of the right order
  EXPECT_GT(sum[1], 0.0);
  const double ratio = sum[0] / sum[1], expected = m20.sea().max_slope() / m40.sea().max_slope();
  EXPECT_NEAR(ratio, expected, 0.15 * expected) << sum[0] << " " << sum[1];
}

// Independent check: the buoyancy and its moment against the cylinder cut by the true surface
// (quadrature above). Under a nearly plane surface (a long, high wave: slope 0.045, curvature
// 2e-4 /m) the sections' tangent planes are exact to ~1e-6 of the volume; a short steep wave
// (6 s, 1.5 m) leaves the surface's curvature over a section, kappa (h^2 + 4 r^2) / 8 in height.
// The moment's axial arm at the sections' centres adds the still-water model's (L/N)^2 error.
TEST(StripSea, BuoyancyAndMomentAgainstTheCylinderCutByTheTrueSurface) {
  const VehicleParams veh = cylinder();
  const double R = 0.5 * veh.d, L = veh.L, V = M_PI * R * R * L;
  struct Case { SeaState sea; double volume_tol; };
  for (const Case& cs : {Case{regular(40.0, 30.0), 2e-6}, Case{regular(1.5, 6.0), 2e-4}}) {
    const Environment env = with_sea(cs.sea);
    const double rho_g = env.rho_water * env.g;
    const Model m(veh, env, strip_options(96));
    std::mt19937_64 gen(9);
    double worst_volume = 0.0, worst_moment = 0.0, worst_flat = 0.0;
    for (int trial = 0; trial < 60; ++trial) {
      const double t = 0.71 * trial;
      double xb[6];
      crossing_state(gen, m, t, 0.3, xb);
      const Kinematics k = Kinematics::of_body(xb);
      const Medium med = m.medium(m.immersion_at(t, k, Regime::Crossing));
      const CylinderSums ref = cut_cylinder(m.sea(), env.x_s, L, R, xb, t);
      worst_volume = std::max(worst_volume, std::abs(med.B / rho_g - ref.volume) / V);
      const double moment = -(med.arm_axial * k.sin_theta + med.arm_lateral * k.cos_theta) * V;
      worst_moment = std::max(worst_moment, std::abs(moment - ref.moment) / (V * L));
      // the still-water model at the CB's elevation: what the local surface changes
      const double eta = m.sea().surface(xb[5], t).eta;
      const ImmersionT<double> flat = physics::strip_immersion(m.strip_hull(), env.x_s + eta, k);
      worst_flat = std::max(worst_flat, std::abs(flat.sigma - ref.volume / V));
    }
    EXPECT_LT(worst_volume, cs.volume_tol) << cs.sea.period;
    EXPECT_LT(worst_moment, cs.volume_tol + 0.5 / (96.0 * 96.0)) << cs.sea.period;
    EXPECT_GT(worst_flat, 100.0 * worst_volume) << cs.sea.period;  // the check can tell
  }
}

// The shares' rates are the time derivatives of the sectional sums along the motion and the
// moving surface (central differences in t of the state advanced along its rates).
TEST(StripSea, RatesAreTheDerivativesOfTheSectionalSums) {
  for (bool line_body : {false, true}) {
    const Model m(presets::torpedo_533(), with_sea(jonswap(1.88, 8.8, 40)), strip_options(24, line_body));
    std::mt19937_64 gen(13);
    int compared = 0;
    for (int trial = 0; trial < 200; ++trial) {
      const double t = 0.53 * trial;
      double xb[6];
      crossing_state(gen, m, t, 0.05, xb);
      const Kinematics k = Kinematics::of_body(xb);
      const ImmersionT<double> im = m.immersion_at(t, k, Regime::Crossing);
      const double dt = 1e-6;
      const double x0_dot = k.vx * k.cos_theta - k.vy * k.sin_theta, y0_dot = k.vx * k.sin_theta + k.vy * k.cos_theta;
      auto at = [&](double d) {
        double x[6] = {xb[0], xb[1], xb[2], xb[3] + d * xb[2], xb[4] + d * x0_dot, xb[5] + d * y0_dot};
        return m.immersion_at(t + d, Kinematics::of_body(x), Regime::Crossing);
      };
      const ImmersionT<double> p = at(dt), q = at(-dt);
      const double fd[4] = {(p.sigma - q.sigma) / (2 * dt), (p.lambda22 - q.lambda22) / (2 * dt),
                            (p.lambda26 - q.lambda26) / (2 * dt), (p.lambda66 - q.lambda66) / (2 * dt)};
      const double an[4] = {im.sigma_dot, im.lambda22_dot, im.lambda26_dot, im.lambda66_dot};
      // a section's share may reach 0 or 1 within +-dt (a kink of the line-body share): skip those
      bool kink = false;
      for (int i = 0; i < 4; ++i)
        if (std::abs(fd[i] - an[i]) > 1e-4 * (std::abs(an[i]) + 1.0)) kink = true;
      if (kink && line_body) continue;
      ++compared;
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(fd[i], an[i], 1e-4 * (std::abs(an[i]) + 1.0)) << i << " " << line_body;
    }
    EXPECT_GT(compared, 150);
  }
}

namespace {
ScenarioConfig strip_sea_scenario(const SeaState& sea, bool line_body = false) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.model = strip_options(24, line_body);
  c.controller.model = ControllerModel::Scheduled;
  c.environment.sea = sea;
  c.options.t_end = 8.0;
  return c;
}
}  // namespace

TEST(StripSea, ZeroHeightIsTheStillWaterRunBitForBit) {
  const ScenarioConfig calm = strip_sea_scenario(SeaState{});
  const ScenarioConfig flat = strip_sea_scenario(jonswap(0.0, 8.0, 100));
  const SimulationResult a = make_simulator(calm).run(calm.x0), b = make_simulator(flat).run(flat.x0);
  ASSERT_GE(a.events.size(), 4u);
  ASSERT_EQ(a.log.rows(), b.log.rows());
  EXPECT_TRUE((a.log.array() == b.log.array() || (a.log.array().isNaN() && b.log.array().isNaN())).all());
  ASSERT_EQ(a.events.size(), b.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) {
    EXPECT_EQ(a.events[i].name, b.events[i].name);
    EXPECT_EQ(a.events[i].t, b.events[i].t);
  }
}

// Each located event, the hull's (its ends' rims) and the fins' (their chord's ends), is a root
// of its height above the moving surface, and agrees with the root of the same height along a
// dense output grid (1e-4 s rows, linear interpolation between them).
TEST(StripSea, EventsSitOnTheMovingSurface) {
  for (const SeaState& st : {regular(1.2, 5.0), jonswap(1.88, 8.8, 60)}) {
    ScenarioConfig c = strip_sea_scenario(st);
    const Model plant(c.plant_vehicle, c.environment, c.model);
    const SimulationResult events_run = make_simulator(c).run(c.x0);
    ASSERT_GE(events_run.events.size(), 4u);
    c.options.t_eval.clear();
    for (double t = 0.0; t <= c.options.t_end; t += 1e-4) c.options.t_eval.push_back(t);
    const SimulationResult dense = make_simulator(c).run(c.x0);
    auto g_of = [&](int i, double t, const double* b) {
      return i < 3 ? plant.surface_heights(t, b)[i] : plant.fin_heights(t, b)[i - 3];
    };
    bool fins_seen = false;
    for (const SurfaceEvent& ev : events_run.events) {
      const std::string& n = ev.name;
      const int i = n.rfind("nose", 0) == 0 ? 0
                    : n.rfind("cb", 0) == 0 ? 1
                    : n.rfind("tail", 0) == 0 ? 2
                    : (n == "fins_reach_surface" || n == "fins_submerge") ? 3
                                                                           : 4;
      fins_seen = fins_seen || i >= 3;
      const Vector6 xb = Model::to_body(ev.state);
      EXPECT_NEAR(g_of(i, ev.t, xb.data()), 0.0, 1e-9) << n;
      double root = std::numeric_limits<double>::quiet_NaN();
      double g_prev = std::numeric_limits<double>::quiet_NaN(), t_prev = 0.0;
      for (Eigen::Index r = 0; r < dense.log.rows(); ++r) {
        Vector6 x;
        x << dense.log(r, column::v), dense.log(r, column::alpha), dense.log(r, column::omega),
            dense.log(r, column::theta), dense.log(r, column::x0), dense.log(r, column::y0);
        const Vector6 b = Model::to_body(x);
        const double t = dense.log(r, column::t), g = g_of(i, t, b.data());
        if (r > 0 && (g_prev < 0.0) != (g < 0.0) && std::abs(t - ev.t) < 1e-3) {
          root = t_prev + (t - t_prev) * g_prev / (g_prev - g);
          break;
        }
        g_prev = g;
        t_prev = t;
      }
      ASSERT_FALSE(std::isnan(root)) << n << " at " << ev.t;
      EXPECT_NEAR(ev.t, root, 1e-7) << n;
    }
    EXPECT_TRUE(fins_seen);
  }
}

// The line-body limit in a sea. The wetted_length model meets the true surface at the exact
// station where the axis crosses it; the line-body sections cut their axis with the tangent
// plane at their centres, which misses the crossing by the surface's curvature over the crossed
// section, at most kappa (h sin(theta) / 2)^2 / 2 in height. So the limit holds to that order
// (second order in 1/N) instead of to rounding: the sigma difference against its bound and its
// fall by ~4 from N = 24 to 48; the same exit run through a regular wave stays within 1e-6 of
// the wetted_length run (events and final state; 1e-9 and 1e-8 in still water).
TEST(StripSea, LineBodyLimitFollowsTheWettedLengthModelToTheCurvatureOverASection) {
  const VehicleParams veh = presets::torpedo_533();
  const SeaState sea = regular(1.5, 6.0);
  ModelOptions wl;
  const Model a(veh, with_sea(sea), wl);
  double worst[2] = {0.0, 0.0};
  int k_index = 0;
  for (int n : {24, 48}) {
    const Model b(veh, with_sea(sea), strip_options(n, true));
    const double curvature = b.sea().max_curvature(), h = veh.L / n;
    std::mt19937_64 gen(21);
    for (int trial = 0; trial < 300; ++trial) {
      const double t = 0.29 * trial;
      double xb[6];
      crossing_state(gen, a, t, 0.05, xb);
      const Kinematics k = Kinematics::of_body(xb);
      const ImmersionT<double> ia = a.immersion_at(t, k, Regime::Crossing);
      const ImmersionT<double> ib = b.immersion_at(t, k, Regime::Crossing);
      const double cp = std::abs(k.cos_theta) - b.sea().max_slope() * std::abs(k.sin_theta);
      const double bound = curvature * std::pow(0.5 * h * std::abs(k.sin_theta), 2) / 2.0 / (cp * veh.L);
      EXPECT_LE(std::abs(ia.sigma - ib.sigma), 1.01 * bound + 1e-14) << n << " " << trial;
      worst[k_index] = std::max(worst[k_index], std::abs(ia.sigma - ib.sigma));
    }
    ++k_index;
  }
  EXPECT_GT(worst[0], 0.0);
  EXPECT_NEAR(worst[0] / worst[1], 4.0, 1.0);

  // The controller inverts the water model (no immersion of its own: the scheduled law would
  // read each model's still-surface immersion, which differ where the still level and the sea
  // disagree on the crossing).
  ScenarioConfig c = scenarios::paper_fig2();
  c.model.density = DensityMode::Physical;
  c.controller.model = ControllerModel::Water;
  c.x0[4] = -20.0;
  c.options.t_end = 3.0;
  c.environment.sea = sea;
  const SimulationResult ra = make_simulator(c).run(c.x0);
  c.model = strip_options(24, true);
  c.model.density = DensityMode::Physical;
  const SimulationResult rb = make_simulator(c).run(c.x0);
  ASSERT_GE(ra.events.size(), 2u);
  ASSERT_EQ(ra.events.size(), rb.events.size());
  for (std::size_t i = 0; i < ra.events.size(); ++i) {
    EXPECT_EQ(ra.events[i].name, rb.events[i].name);
    EXPECT_NEAR(ra.events[i].t, rb.events[i].t, 1e-6);
  }
  const Eigen::Index la = ra.log.rows() - 1, lb = rb.log.rows() - 1;
  EXPECT_EQ(ra.log(la, column::t), rb.log(lb, column::t));
  for (int j = 1; j <= 6; ++j) EXPECT_NEAR(ra.log(la, j), rb.log(lb, j), 1e-6 * (1.0 + std::abs(ra.log(la, j)))) << j;
}

// The controller's model keeps the still surface: the scheduled law's immersion is the
// still-water sections' at the plant's regime, whatever the sea.
TEST(StripSea, PlantInASeaControllerOnTheStillSurface) {
  const Model m(presets::torpedo_533(), with_sea(regular(1.5, 6.0)), strip_options(24));
  const double xb[6] = {20.0, 0.0, 0.0, 0.3, 0.2, 3.0};
  const Kinematics k = Kinematics::of_body(xb);
  const ImmersionT<double> still = m.immersion(k, Regime::Crossing);
  const ImmersionT<double> exact = physics::strip_immersion(m.strip_hull(), m.environment().x_s, k);
  EXPECT_EQ(still.sigma, exact.sigma);
  EXPECT_NE(m.immersion_at(1.0, k, Regime::Crossing).sigma, still.sigma);
}
