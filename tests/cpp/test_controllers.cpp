// Tests of the control laws (docs/controllers.md) at random states against a
// direct transcription of the laws in this file, with f3, g3 computed by an independent
// closed-form transcription of the affine form of docs/model.md (nominal torpedo_533 numbers typed
// in here) and cross-checked with Model::f3_g3 of a fully submerged / fully emerged model. Plus
// the reference model (Reference.*). Test names match tests/python/test_controllers.py.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>

#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/reference.hpp"
#include "hsuv/simulator.hpp"

using namespace hsuv;

namespace {

constexpr double kPiT = 3.14159265358979323846;

// ---- closed form of f3, g3 (docs/model.md), nominal torpedo_533 typed in ----------------------
struct SpecPitch {
  double f3, g3;
};

SpecPitch spec_f3_g3(const Vector6& x, double sigma, double s_b, double rho) {
  const double L = 6.0, d = 0.533, S = kPiT * d * d / 4.0, V = 0.85 * S * L, m = 1600.0, Jz = 4200.0;
  const double xc = -0.03, yc = 0.0, l22 = 1170.0 * sigma, l26 = -80.0 * sigma, l66 = 3000.0 * sigma;
  const double Cya = 3.0, Cyd = 1.2, Cyw = 1.2, mza = 0.40, mzd = -0.54, mzw = -0.70;
  const double g = 9.80665, G = m * g, B = sigma * 1025.0 * g * V, dG = G - B;
  const double v = x[0], al = x[1], w = x[2], th = x[3];
  const double a = m + l22, b = m * xc + l26, c = Jz + l66, D = a * c - b * b;
  const double q = 0.5 * rho * v * v, wbar = w * L / v;
  const double MB = -s_b * B * std::sin(th);
  const double Y0 = q * S * (Cya * al + Cyw * wbar) + dG * std::sin(th) - m * v * std::cos(al) * w;
  const double M0 = q * S * L * (mza * al + mzw * wbar) + G * (yc * std::cos(th) + xc * std::sin(th)) + MB -
                    m * xc * v * std::cos(al) * w;
  const double Yd = q * S * Cyd, Md = q * S * L * mzd;
  return {(a * M0 - b * Y0) / D, (a * Md - b * Yd) / D};
}

Vector5 spec_regressor(const Vector6& x) {
  Vector5 d;
  d << x[0] * x[2] * std::cos(x[1]), -x[0] * x[0] * x[1], -x[0] * x[2], std::sin(x[3]), std::cos(x[3]);
  return d;
}

double spec_switch(Switching kind, double s, double delta) {
  switch (kind) {
    case Switching::Sign: return s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0);
    case Switching::BoundaryLayer: return s / (std::abs(s) + delta);
    case Switching::Saturation: return std::max(-1.0, std::min(1.0, s / delta));
  }
  return 0.0;
}

Model paper_model(VehicleParams v = presets::torpedo_533()) {
  ModelOptions o;
  o.density = DensityMode::Paper;
  return Model(v, presets::torpedo_533_environment(), o);
}
Model physical_model() { return Model(presets::torpedo_533(), presets::torpedo_533_environment(), ModelOptions{}); }

struct Case {
  Vector6 x;
  double z1r, z2r, z2r_dot;
};

Case random_case(std::mt19937& rng, bool near_surface) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Case c;
  c.x << 8.0 + 37.0 * U(rng), -0.15 + 0.3 * U(rng), -0.6 + 1.2 * U(rng), -1.2 + 2.4 * U(rng),
      near_surface ? -4.0 + 8.0 * U(rng) : -300.0 + 290.0 * U(rng), -5.0 + 10.0 * U(rng);
  c.z1r = c.x[3] - 0.05 + 0.1 * U(rng);
  c.z2r = c.x[2] - 0.1 + 0.2 * U(rng);
  c.z2r_dot = -0.5 + U(rng);
  return c;
}

ControlInput input_of(const Model& model, const Case& c, double t = 0.3) {
  ControlInput in;
  in.t = t;
  in.x = c.x;
  const Vector6 xb = Model::to_body(c.x);
  in.kin = Kinematics::of_body(xb.data());
  in.regime = model.regime_of(c.x[4], c.x[3]);
  in.in_air = in.regime == Regime::Air;
  in.z1r = c.z1r;
  in.z2r = c.z2r;
  in.z2r_dot = c.z2r_dot;
  return in;
}

/// The controller's (f3h, g3h) by the closed-form transcription, and the same from Model::f3_g3 of
/// the state moved fully under water / fully out of it (or left in place for 'scheduled').
SpecPitch controller_pitch(const Model& model, ControllerModel which, const Vector6& x, double* sigma_out = nullptr) {
  const Environment env = presets::torpedo_533_environment();
  const bool paper = model.options().density == DensityMode::Paper;
  double sigma = 1.0, s_b = 0.0;
  Vector6 moved = x;
  if (which == ControllerModel::Water) {
    moved[4] = -1000.0;
  } else if (which == ControllerModel::Air) {
    sigma = 0.0;
    moved[4] = 1000.0;
  } else {
    const double c = std::cos(x[3]);
    sigma = std::clamp(0.5 + (env.x_s - x[4]) / (6.0 * std::abs(c)), 0.0, 1.0);
    s_b = (c > 0 ? 1.0 : -1.0) * (sigma - 1.0) * 3.0;
  }
  const double rho = paper ? env.rho_water : env.rho_air + sigma * (env.rho_water - env.rho_air);
  const SpecPitch sp = spec_f3_g3(x, sigma, s_b, rho);
  const PitchChannel pc = model.f3_g3(0.3, moved);
  EXPECT_NEAR(pc.f3, sp.f3, 1e-11 * (1.0 + std::abs(sp.f3)));
  EXPECT_NEAR(pc.g3, sp.g3, 1e-11 * std::abs(sp.g3));
  if (sigma_out) *sigma_out = sigma;
  return sp;
}

void expect_rel(double got, double want, double rtol, const char* what) {
  EXPECT_NEAR(got, want, rtol * std::abs(want) + 1e-13) << what;
}

const ControllerModel kModels[] = {ControllerModel::Water, ControllerModel::Scheduled, ControllerModel::Air};

}  // namespace

// ------------------------------------------------------------------------------------------------
TEST(Controllers, SwitchingFunctionsMatchSpec) {
  for (Switching k : {Switching::Sign, Switching::BoundaryLayer, Switching::Saturation})
    for (double s : {-1.0, -0.07, -0.01, 0.0, 1e-9, 0.03, 0.2, 5.0})
      EXPECT_DOUBLE_EQ(switching_value(k, s, 0.05), spec_switch(k, s, 0.05));
}

TEST(Controllers, FlLawMatchesSpec) {
  std::mt19937 rng(10);
  for (bool paper : {false, true}) {
    const Model model = paper ? paper_model() : physical_model();
    for (ControllerModel which : kModels) {
      FeedbackLinearization::Settings g;
      g.kp = 37.0;
      g.kd = 11.5;
      const FeedbackLinearization ctl(model, g, which);
      for (int i = 0; i < 40; ++i) {
        const Case c = random_case(rng, which == ControllerModel::Scheduled);
        const SpecPitch sp = controller_pitch(model, which, c.x);
        const double e1 = c.x[3] - c.z1r, e2 = c.x[2] - c.z2r;
        const double want = (c.z2r_dot - sp.f3 - g.kd * e2 - g.kp * e1) / sp.g3;
        expect_rel(ctl.evaluate(input_of(model, c), nullptr, nullptr).delta_cmd, want, 1e-11, "FL");
      }
    }
  }
}

TEST(Controllers, SmcLawMatchesSpec) {
  std::mt19937 rng(20);
  int fractional = 0;
  for (bool paper : {false, true}) {
    const Model model = paper ? paper_model() : physical_model();
    for (ControllerModel which : kModels) {
      for (Switching sw : {Switching::BoundaryLayer, Switching::Sign, Switching::Saturation}) {
        SlidingModeGains g;
        g.c = 4.0;
        g.k = 7.0;
        g.q_s = 0.3;
        g.delta = 0.04;
        g.switching = sw;
        const SlidingModeController ctl(model, g, which);
        for (int i = 0; i < 40; ++i) {
          const Case c = random_case(rng, which == ControllerModel::Scheduled);
          double sigma = 1.0;
          const SpecPitch sp = controller_pitch(model, which, c.x, &sigma);
          fractional += sigma > 0.0 && sigma < 1.0;
          const double e1 = c.x[3] - c.z1r, e2 = c.x[2] - c.z2r, s = g.c * e1 + e2;
          const double want = (c.z2r_dot - sp.f3 - g.c * e2 - g.k * s - g.q_s * spec_switch(sw, s, g.delta)) / sp.g3;
          const ControlOutput out = ctl.evaluate(input_of(model, c), nullptr, nullptr);
          expect_rel(out.delta_cmd, want, 1e-11, "SMC");
          expect_rel(out.s, s, 1e-14, "s");
          expect_rel(out.lyapunov, 0.5 * s * s, 1e-13, "V");
        }
      }
    }
  }
  EXPECT_GT(fractional, 20);  // the scheduled cases cover the crossing
}

TEST(Controllers, AdaptiveLawMatchesSpec) {
  std::mt19937 rng(30);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const Vector5 scale = (Vector5() << 6.0, 45.0, 6.0, 1.0, 1.0).finished();
  for (bool paper : {false, true}) {
    const Model model = paper ? paper_model() : physical_model();
    const Environment env = presets::torpedo_533_environment();
    for (ControllerModel which : kModels) {
      for (AdaptiveRegressor reg : {AdaptiveRegressor::Vector, AdaptiveRegressor::Scalar}) {
        for (bool variant : {false, true}) {
          AdaptiveSettings st;
          st.gains.q_s = 0.05;
          st.gamma = 17.0;
          st.regressor = reg;
          st.backstep = variant;
          st.density_scaled = variant;
          for (int j = 0; j < 5; ++j) st.phi_reference[j] = 2.0 * U(rng);
          const AdaptiveBacksteppingSMC ctl(model, st, which);
          const int n = reg == AdaptiveRegressor::Vector ? 5 : 1;
          ASSERT_EQ(ctl.num_states(), n);
          for (int i = 0; i < 30; ++i) {
            const Case c = random_case(rng, which == ControllerModel::Scheduled);
            double sigma = 1.0;
            const SpecPitch sp = controller_pitch(model, which, c.x, &sigma);
            const double rho = paper ? env.rho_water : env.rho_air + sigma * (env.rho_water - env.rho_air);
            const double r = variant ? rho / env.rho_water : 1.0;
            const Vector5 dn = spec_regressor(c.x).cwiseQuotient(scale);
            double dbar[5];
            if (n == 5) {
              for (int j = 0; j < 5; ++j) dbar[j] = r * dn[j];
            } else {
              dbar[0] = r * dn.sum();
            }
            double phihat[5], rates[5];
            for (int j = 0; j < n; ++j) phihat[j] = U(rng);
            const double e1 = c.x[3] - c.z1r, e2 = c.x[2] - c.z2r, s = 5.0 * e1 + e2;
            double phi_term = 0.0, tilde2 = 0.0;
            for (int j = 0; j < n; ++j) {
              phi_term += phihat[j] * dbar[j];
              tilde2 += (st.phi_reference[j] - phihat[j]) * (st.phi_reference[j] - phihat[j]);
            }
            const double num = c.z2r_dot - sp.f3 - 5.0 * e2 - (variant ? e1 : 0.0) - phi_term - 8.0 * s -
                               0.05 * s / (std::abs(s) + 0.05);
            const double u = num / sp.g3;
            const double dmax = 30.0 * kPiT / 180.0;
            const double mu = std::clamp((1.1 * dmax - std::abs(u)) / (0.1 * dmax), 0.0, 1.0);
            const ControlOutput out = ctl.evaluate(input_of(model, c), phihat, rates);
            expect_rel(out.delta_cmd, u, 1e-11, "ABSMC u");
            expect_rel(out.s, s, 1e-14, "s");
            expect_rel(out.lyapunov, 0.5 * ((variant ? e1 * e1 : 0.0) + s * s) + 0.5 * tilde2 / 17.0, 1e-12, "V");
            for (int j = 0; j < n; ++j) expect_rel(rates[j], mu * 17.0 * dbar[j] * s, 1e-10, "phihat_dot");
          }
        }
      }
    }
  }
}

TEST(Controllers, AdaptiveSaturationFade) {
  // A deep state whose command (phihat = 0) is ratio * delta_max: choose z2r_dot accordingly.
  const Model model = paper_model();
  const AdaptiveBacksteppingSMC ctl(model, AdaptiveSettings{}, ControllerModel::Water);
  const double dmax = 30.0 * kPiT / 180.0;
  std::mt19937 rng(40);
  for (double ratio : {0.5, 0.999, 1.02, 1.05, 1.08, 1.3, 3.0}) {
    for (double sgn : {1.0, -1.0}) {
      Case c = random_case(rng, false);
      const SpecPitch sp = spec_f3_g3(c.x, 1.0, 0.0, 1025.0);
      const double e1 = c.x[3] - c.z1r, e2 = c.x[2] - c.z2r, s = 5.0 * e1 + e2;
      const double rest = -sp.f3 - 5.0 * e2 - e1 - 8.0 * s - 0.01 * s / (std::abs(s) + 0.05);
      c.z2r_dot = sgn * ratio * dmax * sp.g3 - rest;
      double phihat[5] = {0, 0, 0, 0, 0}, rates[5];
      const ControlOutput out = ctl.evaluate(input_of(model, c), phihat, rates);
      EXPECT_NEAR(out.delta_cmd, sgn * ratio * dmax, 1e-9);
      const double mu = std::clamp((1.1 - ratio) / 0.1, 0.0, 1.0);
      const Vector5 dn = spec_regressor(c.x).cwiseQuotient((Vector5() << 6, 45, 6, 1, 1).finished());
      for (int j = 0; j < 5; ++j) EXPECT_NEAR(rates[j], mu * 20.0 * dn[j] * s, 1e-7 * std::abs(20.0 * dn[j] * s) + 1e-14);
      if (ratio > 1.1) {
        for (int j = 0; j < 5; ++j) EXPECT_EQ(rates[j], 0.0);
      }
    }
  }
}

TEST(Controllers, AdaptiveProjection) {
  const Model model = paper_model();
  AdaptiveSettings st;
  st.phi_max = 2.0;
  st.saturation_fade = false;
  const AdaptiveBacksteppingSMC ctl(model, st, ControllerModel::Water);
  std::mt19937 rng(50);
  int n_out = 0, n_in = 0;
  const double choices[3] = {-2.0, 2.0, 0.3};
  for (int i = 0; i < 30; ++i) {
    const Case c = random_case(rng, false);
    double phihat[5], rates[5];
    for (int j = 0; j < 5; ++j) phihat[j] = choices[(i + 2 * j) % 3];
    const ControlOutput out = ctl.evaluate(input_of(model, c), phihat, rates);
    const Vector5 dn = spec_regressor(c.x).cwiseQuotient((Vector5() << 6, 45, 6, 1, 1).finished());
    for (int j = 0; j < 5; ++j) {
      const double free = 20.0 * dn[j] * out.s;
      const bool outward = (phihat[j] >= 2.0 && free > 0) || (phihat[j] <= -2.0 && free < 0);
      if (outward) {
        EXPECT_EQ(rates[j], 0.0);
        ++n_out;
      } else {
        EXPECT_NEAR(rates[j], free, 1e-10 * std::abs(free) + 1e-15);
        n_in += std::abs(phihat[j]) >= 2.0;
      }
    }
  }
  EXPECT_GT(n_out, 5);
  EXPECT_GT(n_in, 5);
}

// The scheduled model's shed-mass rate follows the plant's regime, not the value of sigma: at the
// located nose event sigma rounds to exactly 1 in the crossing, where the plant's shed-mass term
// already acts; the law must see the same (else its sample jumps with the last bit of sigma).
TEST(Controllers, ScheduledModelUsesThePlantRegime) {
  ModelOptions o;
  o.kappa = 0.5;
  const Environment env = presets::torpedo_533_environment();
  const Model model(presets::torpedo_533(), env, o);
  const SlidingModeController smc(model, SlidingModeGains{}, ControllerModel::Scheduled);
  Case c;
  c.x << 30.0, 0.02, 0.1, 0.0, env.x_s - 0.5 * model.vehicle().L, 0.0;  // theta = 0: the nose on the surface
  c.z1r = c.z2r = c.z2r_dot = 0.0;
  ControlInput in = input_of(model, c);
  ASSERT_EQ(smc.immersion(in).sigma, 1.0);
  ASSERT_NE(model.sigma_rate(in.kin, Regime::Crossing), 0.0);
  in.regime = Regime::Crossing;
  const PitchChannel crossing = smc.pitch_channel(in);
  const PitchChannel shed = model.pitch_channel(in.t, in.kin, Immersion{1.0, 0.0}, Regime::Crossing);
  const PitchChannel still = model.pitch_channel(in.t, in.kin, Immersion{1.0, 0.0}, Regime::Submerged);
  EXPECT_EQ(crossing.f3, shed.f3);
  EXPECT_EQ(crossing.g3, shed.g3);
  EXPECT_GT(std::abs(crossing.f3 - still.f3), 1e-6 * std::abs(still.f3));  // the shed-mass term acts
  in.regime = Regime::Submerged;
  EXPECT_EQ(smc.pitch_channel(in).f3, still.f3);
}

TEST(Controllers, PidLawMatchesSpec) {
  PidGains g;
  g.kp = 2.5;
  g.ki = 1.3;
  g.kd = 0.4;
  g.k_aw = 7.0;
  g.delta_max = 25.0 * kPiT / 180.0;
  const PidController ctl(g);
  const Model model = physical_model();
  std::mt19937 rng(60);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int n_sat = 0;
  for (int i = 0; i < 80; ++i) {
    const Case c = random_case(rng, false);
    const double I = U(rng) * (i % 2 ? 3.0 : 0.05);
    double xc[1] = {I}, rate[1];
    const ControlOutput out = ctl.evaluate(input_of(model, c), xc, rate);
    const double e1 = c.x[3] - c.z1r, e2 = c.x[2] - c.z2r;
    const double u = g.kp * e1 + g.ki * I + g.kd * e2;
    const double sat = std::clamp(u, -g.delta_max, g.delta_max);
    expect_rel(out.delta_cmd, u, 1e-13, "PID u");
    EXPECT_NEAR(rate[0], e1 + g.k_aw * (sat - u) / g.ki, 1e-12);
    n_sat += std::abs(u) > g.delta_max;
  }
  EXPECT_GT(n_sat, 20);
}

TEST(Controllers, BadControllerInputsRaise) {
  const Model model = paper_model();
  auto smc = [&](double c, double k, double q, double d) {
    SlidingModeGains g;
    g.c = c;
    g.k = k;
    g.q_s = q;
    g.delta = d;
    SlidingModeController ctl(model, g);
  };
  EXPECT_THROW(smc(5, -1, 0.01, 0.05), std::invalid_argument);
  EXPECT_THROW(smc(0, 8, 0.01, 0.05), std::invalid_argument);
  EXPECT_THROW(smc(5, 8, -0.01, 0.05), std::invalid_argument);
  EXPECT_THROW(smc(5, 8, 0.01, 0.0), std::invalid_argument);
  EXPECT_THROW(smc(5, 8, 0.01, std::nan("")), std::invalid_argument);
  EXPECT_NO_THROW(smc(5, 8, 0.01, 0.05));
  FeedbackLinearizationGains fg;
  fg.kp = -1.0;
  EXPECT_THROW(FeedbackLinearization(model, fg), std::invalid_argument);
  AdaptiveSettings st;
  st.gamma = -1.0;
  EXPECT_THROW(AdaptiveBacksteppingSMC(model, st), std::invalid_argument);
  st = AdaptiveSettings{};
  st.phi_max = 0.0;
  EXPECT_THROW(AdaptiveBacksteppingSMC(model, st), std::invalid_argument);
  st = AdaptiveSettings{};
  st.scale[2] = 0.0;
  EXPECT_THROW(AdaptiveBacksteppingSMC(model, st), std::invalid_argument);
  PidGains pg;
  pg.ki = -1.0;
  EXPECT_THROW(PidController{pg}, std::invalid_argument);
}

// ------------------------------------------------------------------------------------------------
// Reference model (eq. 5 corrected)

TEST(Reference, FromPaper) {
  const ReferenceModel r = ReferenceModel::from_paper(-1.0, -0.3);
  EXPECT_EQ(r.k1, 1.0);
  EXPECT_EQ(r.k2, 0.3);
  const ReferenceModel d{};
  EXPECT_EQ(d.k1, 1.0);
  EXPECT_EQ(d.k2, 0.3);
  const ReferenceModel w = ReferenceModel::from_wn_zeta(2.0, 0.7);
  EXPECT_DOUBLE_EQ(w.k1, 4.0);
  EXPECT_DOUBLE_EQ(w.k2, 2.8);
  EXPECT_THROW((ReferenceModel{-1.0, 0.3}.validate()), std::invalid_argument);
  EXPECT_THROW((ReferenceModel{1.0, 0.0}.validate()), std::invalid_argument);
  EXPECT_THROW(ReferenceModel::from_wn_zeta(-1.0, 0.7), std::invalid_argument);
}

TEST(Reference, CommandValues) {
  const double A = 5.0 * kPiT / 180.0;
  EXPECT_DOUBLE_EQ(Command::sine(A, 0.1).value(1.7), A * std::sin(2 * kPiT * 0.1 * 1.7));
  EXPECT_EQ(Command::step(A, 1.0).value(0.999), 0.0);
  EXPECT_EQ(Command::step(A, 1.0).value(1.0), A);
  const Command ss = Command::smooth_step(A, 1.0, 2.0);
  EXPECT_EQ(ss.value(0.5), 0.0);
  EXPECT_DOUBLE_EQ(ss.value(2.0), 0.5 * A);  // quintic at mid-rise
  EXPECT_DOUBLE_EQ(ss.value(3.5), A);
  const Command tb = Command::table({0.0, 2.0, 3.5}, {0.0, 0.1, -0.2});
  EXPECT_DOUBLE_EQ(tb.value(1.0), 0.05);
  EXPECT_DOUBLE_EQ(tb.value(3.0), 0.1 - 0.3 * 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(tb.value(9.0), -0.2);
  EXPECT_THROW(Command::table({0.0, 0.0}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(Command::smooth_step(A, 0.0, 0.0), std::invalid_argument);
}

namespace {
/// z1r(t) of z'' + k2 z' + k1 z = k1 A (underdamped), z(0) = z10, z'(0) = z20.
double step_response(double t, double k1, double k2, double A, double z10, double z20, double* zdot = nullptr) {
  const double wn = std::sqrt(k1), zeta = k2 / (2.0 * wn), wd = wn * std::sqrt(1.0 - zeta * zeta);
  const double C1 = z10 - A, C2 = (z20 + zeta * wn * C1) / wd, e = std::exp(-zeta * wn * t);
  if (zdot)
    *zdot = e * (-zeta * wn * (C1 * std::cos(wd * t) + C2 * std::sin(wd * t)) +
                 wd * (-C1 * std::sin(wd * t) + C2 * std::cos(wd * t)));
  return A + e * (C1 * std::cos(wd * t) + C2 * std::sin(wd * t));
}
}  // namespace

TEST(Reference, StepResponseMatchesAnalytic) {
  // The reference model integrated inside a closed loop (SMC, exact model, 500 m deep) from
  // z(0) = (theta0, omega0) = (0.05, 0.02), driven by a 5 deg step at t = 0; and unity DC gain.
  const Model model = paper_model();
  auto ctl = std::make_shared<SlidingModeController>(model);
  const double A = 5.0 * kPiT / 180.0;
  for (const ReferenceModel ref : {ReferenceModel{1.0, 0.3}, ReferenceModel::from_wn_zeta(2.0, 0.7)}) {
    SimulationOptions opt;
    opt.t_end = 8.0;
    for (int i = 0; i <= 80; ++i) opt.t_eval.push_back(0.1 * i);
    const Simulator sim(model, ctl, ref, Command::step(A), Perturbation{}, opt);
    Vector6 x0;
    x0 << 20.0, 0.0, 0.02, 0.05, -500.0, 0.0;
    const SimulationResult r = sim.run(x0);
    ASSERT_TRUE(r.ok()) << r.message;
    double worst = 0.0;
    for (Eigen::Index i = 0; i < r.log.rows(); ++i) {
      double zd;
      const double z = step_response(r.log(i, column::t), ref.k1, ref.k2, A, 0.05, 0.02, &zd);
      worst = std::max({worst, std::abs(r.log(i, column::z1r) - z), std::abs(r.log(i, column::z2r) - zd)});
    }
    EXPECT_LT(worst, 1e-12) << "k1 " << ref.k1;  // measured ~1e-14 (RK4 dt 1 ms)
    if (ref.k1 == 4.0) EXPECT_NEAR(r.log(r.log.rows() - 1, column::z1r) / A, 1.0, 2e-5);  // DC gain 1
  }
}
