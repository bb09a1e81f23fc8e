// The sea: the dispersion relation, the linear wave field against the equations it must satisfy
// (continuity, the kinematic and dynamic free-surface conditions, the sea bed), an irregular
// sea's variance, and the plant in a sea: a sea of zero height is the still-water run bit for
// bit, the surface events sit on the moving surface (against a densely sampled root), and the
// lanes kernel runs a sea bit for bit as the scalar path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <limits>
#include <random>

#include "hsuv/batch.hpp"
#include "hsuv/controllers.hpp"
#include "hsuv/lanes.hpp"
#include "hsuv/scenario.hpp"
#include "hsuv/sea.hpp"
#include "sea_states.hpp"
#include "engine_parity.hpp"

using namespace hsuv;
using hsuv::testing::jonswap;
using hsuv::testing::regular;

namespace {
constexpr double g0 = 9.80665;
}  // namespace

TEST(Sea, DispersionRelationToMachinePrecision) {
  for (double depth : {0.5, 3.0, 20.0, 200.0, 5000.0}) {
    for (double T : {2.0, 6.0, 12.0, 30.0}) {
      const double omega = 2.0 * M_PI / T;
      const double k = wave_number(omega, g0, depth);
      EXPECT_NEAR(g0 * k * std::tanh(k * depth) / (omega * omega), 1.0, 1e-15) << depth << " " << T;
    }
  }
  EXPECT_EQ(wave_number(1.3, g0, std::numeric_limits<double>::infinity()), 1.3 * 1.3 / g0);
}

// u = grad(phi) of linear theory: div u = 0 in the water, u_z = d eta/dt and d u_y/dt = -g d eta/dy
// at the still level (the linearised kinematic and dynamic conditions), u_z = 0 on the bed, and
// the accelerations are the time derivatives of the velocities. Central differences: O(h^2).
TEST(Sea, FieldSatisfiesContinuityAndTheFreeSurfaceConditions) {
  for (const SeaState& st : {regular(1.5, 7.0), regular(1.0, 6.0, 0.3, 8.0, -1.0), jonswap(2.0, 8.0, 40)}) {
    const Sea sea(st, g0);
    const double h = 1e-4;
    for (double y : {-13.0, 0.0, 4.2}) {
      for (double t : {0.0, 1.7, 9.1}) {
        const double z = -1.3;
        auto u = [&](double zz, double yy, double tt) { return sea.flow(zz, yy, tt); };
        const double div = (u(z, y + h, t).u_y0 - u(z, y - h, t).u_y0) / (2 * h) +
                           (u(z + h, y, t).u_x0 - u(z - h, y, t).u_x0) / (2 * h);
        const WaterFlowT<double> w = u(z, y, t);
        const double scale = std::abs(w.a_x0) + std::abs(w.a_y0) + 1.0;
        EXPECT_NEAR(div, 0.0, 1e-6 * scale);
        EXPECT_NEAR((u(z, y, t + h).u_y0 - u(z, y, t - h).u_y0) / (2 * h), w.a_y0, 1e-6 * scale);
        EXPECT_NEAR((u(z, y, t + h).u_x0 - u(z, y, t - h).u_x0) / (2 * h), w.a_x0, 1e-6 * scale);
        // irrotational: d u_y / dz = d u_z / dy
        EXPECT_NEAR((u(z + h, y, t).u_y0 - u(z - h, y, t).u_y0) / (2 * h),
                    (u(z, y + h, t).u_x0 - u(z, y - h, t).u_x0) / (2 * h), 1e-6 * scale);
        // free-surface conditions at z = 0 (the water there: the sea is evaluated under a crest)
        const SurfaceT<double> s = sea.surface(y, t);
        const double zs = std::min(0.0, s.eta);
        const WaterFlowT<double> w0 = sea.flow(zs, y, t);
        if (s.eta >= 0.0) {
          EXPECT_NEAR(w0.u_x0, s.rate, 1e-12 * (1.0 + std::abs(s.rate)));
          EXPECT_NEAR(w0.a_y0, -g0 * s.slope, 1e-12 * (1.0 + std::abs(g0 * s.slope)));
        }
        EXPECT_NEAR((sea.surface(y, t + h).eta - sea.surface(y, t - h).eta) / (2 * h), s.rate, 1e-7);
        EXPECT_NEAR((sea.surface(y + h, t).eta - sea.surface(y - h, t).eta) / (2 * h), s.slope, 1e-7);
        // above the surface the air is still
        const WaterFlowT<double> air = sea.flow(s.eta + 0.01, y, t);
        EXPECT_EQ(air.u_x0, 0.0);
        EXPECT_EQ(air.u_y0, 0.0);
        if (std::isfinite(st.depth)) EXPECT_NEAR(sea.flow(-st.depth, y, t).u_x0, 0.0, 1e-14);
      }
    }
  }
}

TEST(Sea, RegularWaveHasItsHeightAndTravelsItsWay) {
  const Sea sea(regular(2.0, 8.0), g0);
  ASSERT_EQ(sea.size(), 1);
  EXPECT_EQ(sea.amplitudes()[0], 1.0);
  const double k = sea.wave_numbers()[0], c = 2 * M_PI / 8.0 / k;  // phase speed
  EXPECT_GT(k, 0.0);
  // the crest moves to +y0 at the phase speed
  EXPECT_NEAR(sea.surface(c * 1.3 + 2.0, 1.3).eta, sea.surface(2.0, 0.0).eta, 1e-12);
  const Sea back(regular(2.0, 8.0, 0.3, std::numeric_limits<double>::infinity(), -1.0), g0);
  EXPECT_NEAR(back.surface(-c * 1.3 + 2.0, 1.3).eta, back.surface(2.0, 0.0).eta, 1e-12);
  // horizontal velocity under a crest points along the travel
  const double y_crest = -0.3 / k;  // psi = k y + 0.3 = 0 at t = 0
  EXPECT_GT(sea.flow(-0.5, y_crest, 0.0).u_y0, 0.0);
  EXPECT_LT(back.flow(-0.5, 0.3 / k, 0.0).u_y0, 0.0);
}

// The variance of a long record (4 hours) of eta is Hs^2 / 16 within 2 % in Hs.
TEST(Sea, IrregularSeaReproducesItsSignificantHeight) {
  for (int seed : {1, 2, 3}) {
    const double hs = 1.88, tp = 8.8;
    const Sea sea(jonswap(hs, tp, 200, seed), g0);
    double m0 = 0.0;
    for (double a : sea.amplitudes()) m0 += 0.5 * a * a;
    EXPECT_NEAR(4.0 * std::sqrt(m0), hs, 1e-12);
    double sum = 0.0, sum2 = 0.0;
    const int n = 4 * 3600 * 4;
    for (int i = 0; i < n; ++i) {
      const double e = sea.surface(0.0, 0.25 * i).eta;
      sum += e;
      sum2 += e * e;
    }
    const double var = sum2 / n - (sum / n) * (sum / n);
    EXPECT_NEAR(4.0 * std::sqrt(var) / hs, 1.0, 0.02) << seed;
  }
}

TEST(Sea, ValidationNamesTheField) {
  SeaState s = regular(1.0, 6.0);
  s.direction = 0.5;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SeaState.direction"), std::string::npos) << e.what();
  }
  s = regular(10.0, 3.0);  // H / lambda = 10 / 14 m: breaks
  try {
    s.validate();
    ADD_FAILURE() << "a breaking wave passed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SeaState.height"), std::string::npos) << e.what();
  }
  s = jonswap(2.0, 8.0, 0);
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s = jonswap(2.0, -8.0, 10);
  EXPECT_THROW(s.validate(), std::invalid_argument);
}

namespace {
ScenarioConfig sea_scenario(const SeaState& sea) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.environment.sea = sea;
  c.options.t_end = 8.0;
  return c;
}
}  // namespace

TEST(Sea, ZeroHeightIsTheStillWaterRunBitForBit) {
  const ScenarioConfig calm = sea_scenario(SeaState{});
  SeaState zero = jonswap(0.0, 8.0, 100);
  const ScenarioConfig flat = sea_scenario(zero);
  const SimulationResult a = make_simulator(calm).run(calm.x0), b = make_simulator(flat).run(flat.x0);
  ASSERT_EQ(a.log.rows(), b.log.rows());
  EXPECT_TRUE((a.log.array() == b.log.array() || (a.log.array().isNaN() && b.log.array().isNaN())).all());
  ASSERT_EQ(a.events.size(), b.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) EXPECT_EQ(a.events[i].t, b.events[i].t);
}

TEST(Sea, WavesChangeTheRun) {
  const ScenarioConfig calm = sea_scenario(SeaState{});
  const ScenarioConfig wavy = sea_scenario(regular(1.0, 6.0));
  const SimulationResult a = make_simulator(calm).run(calm.x0), b = make_simulator(wavy).run(wavy.x0);
  ASSERT_FALSE(b.events.empty());
  EXPECT_NE(a.events.front().t, b.events.front().t);
}

// Each located event is a root of its height above the moving surface: against the root of the
// same height along a dense output grid (bisection between grid rows, each sample evaluated from
// the interpolated state at that time would need the dense output; a 1e-4 s grid and linear
// interpolation of g are accurate to ~|g''| h^2 / 8 ~ 1e-8 s here).
TEST(Sea, EventsSitOnTheMovingSurface) {
  for (const SeaState& st : {regular(1.2, 5.0), jonswap(1.88, 8.8, 60)}) {
    ScenarioConfig c = sea_scenario(st);
    Model plant(c.plant_vehicle, c.environment, c.model);
    const SimulationResult events_run = make_simulator(c).run(c.x0);
    ASSERT_GE(events_run.events.size(), 2u);
    c.options.t_eval.clear();
    for (double t = 0.0; t <= c.options.t_end; t += 1e-4) c.options.t_eval.push_back(t);
    const SimulationResult dense = make_simulator(c).run(c.x0);
    for (const SurfaceEvent& ev : events_run.events) {
      const int i = ev.name.rfind("nose", 0) == 0 ? 0 : (ev.name.rfind("cb", 0) == 0 ? 1 : 2);
      const Vector6 xb = Model::to_body(ev.state);
      EXPECT_NEAR(plant.surface_heights(ev.t, xb.data())[i], 0.0, 1e-9) << ev.name;
      // the dense root
      double root = std::numeric_limits<double>::quiet_NaN();
      double g_prev = std::numeric_limits<double>::quiet_NaN(), t_prev = 0.0;
      for (Eigen::Index r = 0; r < dense.log.rows(); ++r) {
        Vector6 x;
        x << dense.log(r, column::v), dense.log(r, column::alpha), dense.log(r, column::omega),
            dense.log(r, column::theta), dense.log(r, column::x0), dense.log(r, column::y0);
        const Vector6 b = Model::to_body(x);
        const double t = dense.log(r, column::t), g = plant.surface_heights(t, b.data())[i];
        if (r > 0 && (g_prev < 0.0) != (g < 0.0) && std::abs(t - ev.t) < 1e-3) {
          root = t_prev + (t - t_prev) * g_prev / (g_prev - g);
          break;
        }
        g_prev = g;
        t_prev = t;
      }
      ASSERT_FALSE(std::isnan(root)) << ev.name << " at " << ev.t;
      EXPECT_NEAR(ev.t, root, 1e-7) << ev.name;
    }
  }
}

// Runs in a sea through the lanes kernel equal the scalar path's bit for bit: every run its own
// stretch of its own sea (height, period, phase, launch time, direction, seed), one run in still
// water among them (height 0), RK4 and DOPRI5, any lane position and thread count; and a single
// run through the kernel equals its scalar run.
TEST(Sea, RunsInTheLanesKernelBitForBit) {
  const std::vector<std::string> names = {"sea.height", "sea.period", "sea.phase", "sea.time_offset",
                                          "sea.direction", "sea.seed"};
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 13;  // not a multiple of the lane count
  RowMatrix v(n, static_cast<Eigen::Index>(names.size()));
  for (int i = 0; i < n; ++i) {
    v(i, 0) = i == 5 ? 0.0 : 0.5 + 2.0 * u(gen);
    v(i, 1) = 6.0 + 4.0 * u(gen);
    v(i, 2) = 6.283185307179586 * u(gen);
    v(i, 3) = 600.0 * u(gen);
    v(i, 4) = u(gen) < 0.5 ? -1.0 : 1.0;
    v(i, 5) = static_cast<double>(1 + i);
  }
  for (const SeaState& st : {regular(1.0, 8.0), jonswap(1.88, 8.8, 40)}) {
    for (const IntegratorKind integrator : {IntegratorKind::Rk4, IntegratorKind::Dopri5}) {
      ScenarioConfig c = sea_scenario(st);
      c.options.integrator = integrator;
      c.options.rtol = 1e-7;
      c.options.atol = 1e-9;
      RowMatrix vs = v;
      if (st.kind == SeaState::Kind::Regular) vs.col(0) *= 0.4;  // below the breaking steepness
      const std::string what = std::string(st.kind == SeaState::Kind::Regular ? "regular" : "jonswap") + " " +
                               (integrator == IntegratorKind::Rk4 ? "rk4" : "dopri5");
      const auto r = hsuv::testing::expect_engines_bit_identical(c, names, vs, 2, what);
      const auto& mn = r.scalar.metric_names;
      const Eigen::Index exit_col = std::find(mn.begin(), mn.end(), "exit_time") - mn.begin();
      int crossed = 0;
      for (Eigen::Index i = 0; i < vs.rows(); ++i) {
        EXPECT_EQ(r.scalar.status[i], 0) << what << " run " << i << ": " << r.scalar.messages[i];
        crossed += std::isfinite(r.scalar.metrics(i, exit_col));
      }
      EXPECT_GT(crossed, n / 2) << what;  // the runs meet the waves
      // one run through the kernel alone, and its scalar run
      ScenarioConfig one = c;
      for (std::size_t j = 0; j < names.size(); ++j) set_parameter(one, names[j], vs(3, static_cast<Eigen::Index>(j)));
      const LaneRunResult alone = LanesKernel(c, names, 0.0).run_one(one);
      const SimulationResult single = make_simulator(one).run(one.x0);
      const std::vector<double> a = alone.metrics.values(), b = single.metrics.values();
      ASSERT_EQ(a.size(), b.size());
      EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0) << what;
      EXPECT_FALSE(alone.scalar) << what;  // the kernel's own run, not a hand-off to the scalar path
    }
  }
}

// Submerged in a sea the plant takes the fixed medium with the flow relative to the water (the
// form the lanes kernel steps): against the general forces at sigma = 1 written out here (fluid
// forces in the relative flow, the Froude-Krylov and added-mass terms of the water's
// acceleration, M(1)^-1), linear and cross-flow hydrodynamics, at states around the hull.
TEST(Sea, SubmergedFixedMediumEqualsTheGeneralForces) {
  for (const Hydrodynamics hydro : {Hydrodynamics::Linear, Hydrodynamics::CrossFlow}) {
    ScenarioConfig c = sea_scenario(jonswap(3.25, 9.7, 60));
    c.model.hydrodynamics = hydro;
    c.model.density = DensityMode::Physical;
    const Model plant(c.plant_vehicle, c.environment, c.model);
    const PlantCoefficients& p = plant.coefficients();
    std::mt19937_64 gen(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    double worst = 0.0;
    for (int n = 0; n < 200; ++n) {
      const double xb[6] = {20.0 + 5.0 * u(gen), 2.0 * u(gen), 0.5 * u(gen), 0.6 * u(gen),
                            c.environment.x_s - 12.0 - 3.0 * (u(gen) + 1.0), 50.0 * u(gen)};
      const double t = 5.0 * (u(gen) + 1.0), delta = 0.3 * u(gen);
      ASSERT_EQ(plant.regime_at(t, xb), Regime::Submerged);
      PlantInput input;
      input.delta_e = delta;
      double got[6];
      plant.body_derivatives(t, xb, input, Regime::Submerged, got);
      // the general path, written out
      const Kinematics k = Kinematics::of_body(xb);
      const WaterFlowT<double> w = plant.sea().flow(xb[4] - c.environment.x_s, xb[5], t);
      const physics::RelativeFlowT<double> r = physics::relative_flow(k, w);
      const Medium med = plant.medium(Immersion{1.0, 0.0});
      physics::ForcesT<double> f = physics::forces(p, plant.options(), p.thrust0, k, r.flow, med, 0.0, true);
      const double rho_V = p.rho_water * c.plant_vehicle.V;
      f.Fx += (rho_V + med.lambda11) * r.a_x;
      f.Fy += (rho_V + med.lambda22) * r.a_y;
      f.Mz += med.lambda26 * r.a_y;
      const BodyAccelerationT<double> a = physics::acceleration_of(f, p, plant.options(), med, delta);
      const double want[3] = {a.n0, a.n1, a.n2};
      for (int i = 0; i < 3; ++i) {
        const double scale = 1.0 + std::abs(want[i]);
        worst = std::max(worst, std::abs(got[i] - want[i]) / scale);
      }
      EXPECT_GT(std::abs(r.a_x) + std::abs(r.a_y), 1e-3);  // the water moves here
    }
    std::printf("submerged in a sea, fixed medium against the general forces: worst %.2e (%s)\n", worst,
                hydro == Hydrodynamics::Linear ? "linear" : "cross_flow");
    EXPECT_LT(worst, 1e-12) << (hydro == Hydrodynamics::Linear ? "linear" : "cross_flow");
  }
}

// The scheduled law's immersion in a sea: the plant's regime follows the moving surface, the
// law's estimate the still level. Where the hull crosses a wave the still level puts it clear
// of (all under or all over x_s), the estimate is the still level's medium, never a wetted
// fraction outside [0, 1] (a negative density would turn the elevator's sign); inside the still
// crossing it is the still formula.
TEST(Sea, ScheduledLawsImmersionStaysAMedium) {
  ScenarioConfig c = sea_scenario(regular(1.0, 8.0));
  c.model.density = DensityMode::Physical;
  c.controller.model = ControllerModel::Scheduled;
  const auto ctrl = make_controller(c);
  const auto& law = static_cast<const ModelBasedController&>(*ctrl);
  const double L = c.plant_vehicle.L, xs = c.environment.x_s;
  for (const double depth : {0.52 * L, 0.05 * L, -0.52 * L}) {  // x_s - x0, theta 80 deg
    const double xb[6] = {20.0, 0.0, 0.0, 1.4, xs - depth, 0.0};
    const Kinematics k = Kinematics::of_body(xb);
    const Immersion im = law.immersion(k, Regime::Crossing);
    const double still = 0.5 + depth / (L * std::cos(1.4));
    if (still > 1.0) EXPECT_EQ(im.sigma, 1.0) << depth;
    else if (still < 0.0) EXPECT_EQ(im.sigma, 0.0) << depth;
    else EXPECT_NEAR(im.sigma, still, 1e-12) << depth;
    EXPECT_GE(law.model().medium(im).rho, c.environment.rho_air) << depth;
  }
}
