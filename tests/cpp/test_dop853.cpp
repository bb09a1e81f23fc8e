// Tests of the DOP853 stepper (hsuv/integrators.hpp, docs/integrators.md): the tableau's order
// conditions, the observed orders of the step and of the dense output, published problems
// against closed forms (y' = -y, the harmonic oscillator, Kepler orbits, the Arenstorf orbit),
// event location, the guards, and the water-exit closed loop against DOPRI5.
#include "hsuv/integrators.hpp"
#include "hsuv/scenario.hpp"
#include "hsuv/simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace {

using hsuv::Dop853;
using hsuv::Dopri5;
using hsuv::EventAction;
using hsuv::FunctionSystem;
using hsuv::IntegrationStatus;
using hsuv::StateVector;
using hsuv::StepperOptions;
namespace tab = hsuv::dop853;

StateVector vec(std::initializer_list<double> values) {
  StateVector v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double value : values) v[i++] = value;
  return v;
}

constexpr double kPi = 3.14159265358979323846;

double measured_order(double err_h, double err_half_h) { return std::log2(err_h / err_half_h); }

// ---- The tableau ------------------------------------------------------------------------------

/// sum_i w_i c_i^(k-1) over the first n stages.
double moment(const double* w, int n, int k) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += w[i] * std::pow(tab::c[i], k - 1);
  return sum;
}

TEST(Dop853Tableau, RowSumsAreTheNodes) {
  for (int i = 1; i < 16; ++i) {
    double sum = 0.0;
    for (int j = 0; j < i; ++j) sum += tab::a[i][j];
    EXPECT_NEAR(sum, tab::c[i], 2e-14) << "row " << i;
  }
}

// b = a[12]: sum b_i c_i^(k-1) = 1/k for k <= 8 (the quadrature conditions of order 8), and not
// for k = 9 (so the test sees the coefficients, not a tautology).
TEST(Dop853Tableau, WeightsIntegratePolynomialsToDegreeSeven) {
  const double* b = tab::a[12];
  for (int k = 1; k <= 8; ++k) EXPECT_NEAR(moment(b, 12, k), 1.0 / k, 1e-15) << "k = " << k;
  EXPECT_GT(std::abs(moment(b, 12, 9) - 1.0 / 9), 1e-6);
}

// A few rooted-tree conditions of orders 3 to 8 (sum over the 12 stages of the step).
TEST(Dop853Tableau, TreeConditions) {
  auto a_times = [](const std::vector<double>& v) {  // (A v)_i
    std::vector<double> r(12, 0.0);
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < i; ++j) r[i] += tab::a[i][j] * v[j];
    return r;
  };
  auto b_dot = [](const std::vector<double>& v) {
    double s = 0.0;
    for (int i = 0; i < 12; ++i) s += tab::a[12][i] * v[i];
    return s;
  };
  auto times = [](std::vector<double> u, const std::vector<double>& v) {
    for (int i = 0; i < 12; ++i) u[i] *= v[i];
    return u;
  };
  const std::vector<double> c(tab::c, tab::c + 12);
  const std::vector<double> ac = a_times(c);
  EXPECT_NEAR(b_dot(ac), 1.0 / 6, 1e-15);                        // order 3
  EXPECT_NEAR(b_dot(times(c, ac)), 1.0 / 8, 1e-15);              // order 4
  EXPECT_NEAR(b_dot(a_times(times(c, c))), 1.0 / 12, 1e-15);     // order 4
  EXPECT_NEAR(b_dot(a_times(ac)), 1.0 / 24, 1e-15);              // order 4
  EXPECT_NEAR(b_dot(times(ac, ac)), 1.0 / 20, 1e-15);            // order 5
  EXPECT_NEAR(b_dot(times(times(c, c), times(c, ac))), 1.0 / 12, 1e-15);  // order 6: c^3 (A c)
  std::vector<double> tall = c;
  for (int k = 0; k < 6; ++k) tall = a_times(tall);
  EXPECT_NEAR(b_dot(tall), 1.0 / 40320, 1e-17);                  // order 8: A^6 c
  EXPECT_NEAR(b_dot(times(ac, times(ac, ac))), 1.0 / 56, 1e-15);  // order 7: (A c)^3
  EXPECT_NEAR(b_dot(times(times(c, times(c, c)), times(ac, ac))), 1.0 / 32, 1e-15);  // order 8
}

// The embedded estimates: e5 = b - bhat5 with bhat5 of order 5 (its moments vanish for k <= 5),
// bhh of order 3 (on stages 0, 8, 11).
TEST(Dop853Tableau, EmbeddedEstimatesHaveTheirOrders) {
  for (int k = 1; k <= 5; ++k) EXPECT_NEAR(moment(tab::e5, 12, k), 0.0, 2e-15) << "k = " << k;
  EXPECT_GT(std::abs(moment(tab::e5, 12, 6)), 1e-5);
  double bhh[12] = {};
  bhh[0] = tab::bhh[0];
  bhh[8] = tab::bhh[1];
  bhh[11] = tab::bhh[2];
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(moment(bhh, 12, k), 1.0 / k, 1e-15) << "k = " << k;
  EXPECT_GT(std::abs(moment(bhh, 12, 4) - 0.25), 1e-3);
}

// The dense output's weights b_i(s) (x(t0 + s h) = x0 + h sum b_i(s) k_i over the 16 stages,
// stage 12 being f(t0 + h, x1)) integrate polynomials to degree 6: sum b_i(s) c_i^(k-1) = s^k / k
// for k <= 7 -- the quadrature conditions of a 7th-order continuous extension.
TEST(Dop853Tableau, DenseWeightsIntegratePolynomialsToDegreeSix) {
  for (double s : {0.1, 0.3, 0.5, 0.77, 0.9}) {
    const double s1 = 1.0 - s;
    double w[16];
    for (int i = 0; i < 16; ++i) {
      const double b = i < 12 ? tab::a[12][i] : 0.0;
      const double r0 = b, r1 = (i == 0 ? 1.0 : 0.0) - r0, r2 = r0 - (i == 12 ? 1.0 : 0.0) - r1;
      const double r3 = tab::d[0][i], r4 = tab::d[1][i], r5 = tab::d[2][i], r6 = tab::d[3][i];
      w[i] = s * (r0 + s1 * (r1 + s * (r2 + s1 * (r3 + s * (r4 + s1 * (r5 + s * r6))))));
    }
    for (int k = 1; k <= 7; ++k) EXPECT_NEAR(moment(w, 16, k), std::pow(s, k) / k, 1e-14) << "s " << s << " k " << k;
  }
}

// The factors of Dop853::derivative_bound bound the slopes of the dense output's basis
// polynomials on [0, 1], and tightly (within 2 %).
TEST(Dop853Tableau, DenseSlopeBoundsHold) {
  auto slope = [](int m, double s) {  // d/ds of s^a (1 - s)^b for the CONTD8 basis
    const int a[7] = {1, 1, 2, 2, 3, 3, 4}, b[7] = {0, 1, 1, 2, 2, 3, 3};
    const double s1 = 1.0 - s;
    double d = a[m] * std::pow(s, a[m] - 1) * std::pow(s1, b[m]);
    if (b[m] > 0) d -= b[m] * std::pow(s, a[m]) * std::pow(s1, b[m] - 1);
    return std::abs(d);
  };
  for (int m = 0; m < 7; ++m) {
    double worst = 0.0;
    for (int k = 0; k <= 100000; ++k) worst = std::max(worst, slope(m, k / 100000.0));
    EXPECT_LE(worst, Dop853::kDenseSlopeBounds[m]) << "m = " << m;
    EXPECT_GT(worst, 0.98 * Dop853::kDenseSlopeBounds[m]) << "m = " << m;
  }
}

// ---- Orders ---------------------------------------------------------------------------------------

/// Options under which DOP853 runs with the fixed step h (the tolerance never binds).
StepperOptions fixed_step(double h) {
  StepperOptions opts;
  opts.rtol = opts.atol = 1e10;
  opts.h_init = h;
  opts.h_max = h;
  return opts;
}

FunctionSystem a3_system() {  // DETEST A3: y' = y cos t, y = exp(sin t)
  return FunctionSystem(1, [](double t, const StateVector& x, StateVector& d) { d[0] = x[0] * std::cos(t); });
}
double a3_exact(double t) { return std::exp(std::sin(t)); }

template <class Stepper>
double a3_global_error(double t_end, const StepperOptions& opts, long* n_steps = nullptr) {
  FunctionSystem sys = a3_system();
  const hsuv::OdeSolution sol = hsuv::solve<Stepper>(sys, 0.0, vec({1.0}), t_end, opts);
  EXPECT_EQ(sol.result.status, IntegrationStatus::Success) << sol.result.message;
  if (n_steps) *n_steps = sol.result.n_steps;
  double err = 0.0;
  for (std::size_t k = 0; k < sol.t.size(); ++k) err = std::max(err, std::abs(sol.x[k][0] - a3_exact(sol.t[k])));
  return err;
}

// A3 on [0, 10] with fixed steps h = 0.4 / 0.2 / 0.1: the global error falls as h^8.
TEST(Dop853, OrderEightByStepHalving) {
  const double e1 = a3_global_error<Dop853>(10.0, fixed_step(0.4));
  const double e2 = a3_global_error<Dop853>(10.0, fixed_step(0.2));
  const double e3 = a3_global_error<Dop853>(10.0, fixed_step(0.1));
  EXPECT_NEAR(measured_order(e2, e3), 8.0, 0.5) << e1 << " " << e2 << " " << e3;
  EXPECT_GT(measured_order(e1, e2), 7.0) << e1 << " " << e2;
}

/// Error of the dense output at s = 0.37 of one step of size h from the exact A3 value.
double dense_error(double h) {
  FunctionSystem sys = a3_system();
  Dop853 stepper;
  const double t0 = 0.3;
  stepper.reset(sys, t0, vec({a3_exact(t0)}), fixed_step(h));
  EXPECT_EQ(stepper.step(sys, t0 + h), IntegrationStatus::Success);
  StateVector inside, end, start;
  stepper.dense(t0 + 0.37 * h, inside);
  stepper.dense(stepper.t(), end);
  stepper.dense(t0, start);
  EXPECT_NEAR(end[0], stepper.x()[0], 1e-14);  // the interpolant ends on the step's result
  EXPECT_NEAR(start[0], a3_exact(t0), 1e-14);
  return std::abs(inside[0] - a3_exact(t0 + 0.37 * h));
}

// A continuous extension of order 7 has local error O(h^8).
TEST(Dop853, DenseOutputIsSeventhOrder) {
  const double e1 = dense_error(0.4), e2 = dense_error(0.2), e3 = dense_error(0.1);
  EXPECT_NEAR(measured_order(e2, e3), 8.0, 0.5) << e1 << " " << e2 << " " << e3;
  EXPECT_NEAR(measured_order(e1, e2), 8.0, 0.7) << e1 << " " << e2;
}

// The dense output costs three right-hand sides, once per step and only when asked for.
TEST(Dop853, DenseOutputIsEvaluatedOnDemand) {
  FunctionSystem sys = a3_system();
  Dop853 stepper;
  stepper.reset(sys, 0.0, vec({1.0}), fixed_step(0.1));
  ASSERT_EQ(stepper.step(sys, 1.0), IntegrationStatus::Success);
  EXPECT_EQ(stepper.n_rhs(), 13);  // f(t0, y0), 11 stages, f(t0 + h, y1) (h_init: no probe)
  StateVector out;
  stepper.dense(0.05, out);
  EXPECT_EQ(stepper.n_rhs(), 16);
  stepper.dense(0.07, out);
  (void)stepper.derivative_bound(0);
  EXPECT_EQ(stepper.n_rhs(), 16);
  ASSERT_EQ(stepper.step(sys, 1.0), IntegrationStatus::Success);
  EXPECT_EQ(stepper.n_rhs(), 16 + 11 + 1);  // FSAL: 11 stages and f(t + h, y1)
}

struct ScalarProblem {
  const char* name;
  double (*f)(double t, double y);
  double (*exact)(double t);
};

// DETEST A1, A2, A4 (A3 is above). On A3 DOP853's global error does not follow the tolerance
// (here 5.2e-7, 3.3e-7, 6.2e-10 at 1e-6, 1e-8, 1e-10; SciPy 1.17's DOP853 on [0, 20]: 1.4e-6,
// 6.0e-6, 2.5e-9): the error estimate underestimates on some steps there, in both.
const ScalarProblem kDetest[] = {
    {"A1", [](double, double y) { return -y; }, [](double t) { return std::exp(-t); }},
    {"A2", [](double, double y) { return -0.5 * y * y * y; }, [](double t) { return 1.0 / std::sqrt(t + 1.0); }},
    {"A4", [](double, double y) { return 0.25 * y * (1.0 - y / 20.0); },
     [](double t) { return 20.0 / (1.0 + 19.0 * std::exp(-0.25 * t)); }},
};

// Tolerance proportionality over [0, 20]: 100x tighter -> the max error over the accepted points
// falls by at least 30x and stays within 10x the tolerance.
TEST(Dop853, ErrorFollowsTheTolerance) {
  for (const ScalarProblem& p : kDetest) {
    double previous = std::numeric_limits<double>::infinity();
    for (double tol : {1e-6, 1e-8, 1e-10, 1e-12}) {
      FunctionSystem sys(1, [f = p.f](double t, const StateVector& x, StateVector& d) { d[0] = f(t, x[0]); });
      StepperOptions opts;
      opts.rtol = opts.atol = tol;
      const hsuv::OdeSolution sol = hsuv::solve<Dop853>(sys, 0.0, vec({p.exact(0.0)}), 20.0, opts);
      ASSERT_EQ(sol.result.status, IntegrationStatus::Success) << sol.result.message;
      double err = 0.0;
      for (std::size_t k = 0; k < sol.t.size(); ++k) err = std::max(err, std::abs(sol.x[k][0] - p.exact(sol.t[k])));
      EXPECT_LT(err, 10.0 * tol) << p.name << " tol " << tol;
      EXPECT_LT(30.0 * err, previous) << p.name << " tol " << tol;
      previous = err;
    }
  }
}

// At tight tolerances the 8th order pays: A3 on [0, 20] at 1e-8 .. 1e-12 in fewer than half
// DOPRI5's steps.
TEST(Dop853, FewerStepsThanDopri5AtTightTolerance) {
  for (double tol : {1e-8, 1e-10, 1e-12}) {
    StepperOptions opts;
    opts.rtol = opts.atol = tol;
    long steps = 0, steps5 = 0;
    (void)a3_global_error<Dop853>(20.0, opts, &steps);
    (void)a3_global_error<Dopri5>(20.0, opts, &steps5);
    EXPECT_LT(2 * steps, steps5) << "tol " << tol;
  }
}

// ---- Step-size control, by hand ------------------------------------------------------------------

/// DOP853's error of one step of A3 from (t0, y0) with step h, computed here from the tableau:
/// err = |E5|^2 / sqrt(n (|E5|^2 + 0.01 |E3|^2)), E5 = h sum e5_i k_i / sc, E3 = h (sum b_i k_i -
/// bhh_1 k_1 - bhh_2 k_9 - bhh_3 k_12) / sc, sc = atol + rtol max(|y0|, |y1|) (n = 1).
double a3_step_error(double t0, double y0, double h, double tol) {
  double k[12];
  for (int i = 0; i < 12; ++i) {
    double y = y0;
    for (int j = 0; j < i; ++j) y += h * tab::a[i][j] * k[j];
    k[i] = y * std::cos(t0 + tab::c[i] * h);
  }
  double bk = 0.0, e5 = 0.0;
  for (int i = 0; i < 12; ++i) {
    bk += tab::a[12][i] * k[i];
    e5 += tab::e5[i] * k[i];
  }
  const double y1 = y0 + h * bk;
  const double sc = tol + tol * std::max(std::abs(y0), std::abs(y1));
  const double E5 = h * e5 / sc, E3 = h * (bk - tab::bhh[0] * k[0] - tab::bhh[1] * k[8] - tab::bhh[2] * k[11]) / sc;
  return E5 * E5 / std::sqrt(E5 * E5 + 0.01 * E3 * E3);
}

// The proposal after an accepted step is h * clamp(0.9 err^(-1/8), 1/3, 6); after a rejection
// the next accepted step does not grow.
TEST(Dop853, StepSizeControlAsInDop853) {
  const double t0 = 0.3, y0 = a3_exact(t0), h = 0.5;
  const double tol = a3_step_error(t0, y0, h, 1.0) / 0.1;  // err = 0.1 at this tolerance
  FunctionSystem sys = a3_system();
  StepperOptions opts;
  opts.rtol = opts.atol = tol;
  opts.h_init = h;
  Dop853 stepper;
  stepper.reset(sys, t0, vec({y0}), opts);
  ASSERT_EQ(stepper.step(sys, 100.0), IntegrationStatus::Success);
  ASSERT_EQ(stepper.n_rejected(), 0);
  const double err = a3_step_error(t0, y0, h, tol);
  EXPECT_NEAR(err, 0.1, 1e-9);
  EXPECT_NEAR(stepper.h_next(), h * 0.9 * std::pow(err, -1.0 / 8.0), 1e-9 * h);

  // Four times the step: rejected (err ~ 4^9 x 0.1), then accepted at a shorter h whose own
  // proposal would grow -- but no growth right after a rejection.
  opts.h_init = 4.0 * h;
  Dop853 retry;
  retry.reset(sys, t0, vec({y0}), opts);
  ASSERT_EQ(retry.step(sys, 100.0), IntegrationStatus::Success);
  ASSERT_GT(retry.n_rejected(), 0);
  const double err_accepted = a3_step_error(t0, y0, retry.h(), tol);
  ASSERT_LE(err_accepted, 1.0);
  ASSERT_GT(0.9 * std::pow(err_accepted, -1.0 / 8.0), 1.0) << "the test needs a proposal that would grow";
  EXPECT_EQ(retry.h_next(), retry.h());
}

// ---- Published problems against closed forms ---------------------------------------------------

// y' = -y (DETEST A1) on [0, 20] and the harmonic oscillator x'' = -x over 10 periods.
TEST(Dop853, ExponentialDecayAndHarmonicOscillator) {
  StepperOptions opts;
  opts.rtol = opts.atol = 1e-12;
  FunctionSystem decay(1, [](double, const StateVector& x, StateVector& d) { d[0] = -x[0]; });
  const hsuv::OdeSolution s1 = hsuv::solve<Dop853>(decay, 0.0, vec({1.0}), 20.0, opts);
  ASSERT_EQ(s1.result.status, IntegrationStatus::Success);
  for (std::size_t k = 0; k < s1.t.size(); ++k) EXPECT_NEAR(s1.x[k][0], std::exp(-s1.t[k]), 1e-12);

  FunctionSystem oscillator(2, [](double, const StateVector& x, StateVector& d) {
    d[0] = x[1];
    d[1] = -x[0];
  });
  const double t_end = 20.0 * kPi;
  const hsuv::OdeSolution s2 = hsuv::solve<Dop853>(oscillator, 0.0, vec({1.0, 0.0}), t_end, opts);
  ASSERT_EQ(s2.result.status, IntegrationStatus::Success);
  for (std::size_t k = 0; k < s2.t.size(); ++k) {
    EXPECT_NEAR(s2.x[k][0], std::cos(s2.t[k]), 2e-10);
    EXPECT_NEAR(s2.x[k][1], -std::sin(s2.t[k]), 2e-10);
  }
  EXPECT_EQ(s2.t.back(), t_end);
}

/// Kepler orbit (a = 1, period 2 pi) from periapsis, eccentricity e (DETEST D1-D5).
StateVector kepler_exact(double e, double t) {
  const double m = std::remainder(t, 2.0 * kPi);
  double E = m + 0.85 * e * (std::sin(m) >= 0 ? 1.0 : -1.0);
  for (int k = 0; k < 100; ++k) {
    const double dE = (E - e * std::sin(E) - m) / (1.0 - e * std::cos(E));
    E -= dE;
    if (std::abs(dE) < 1e-16) break;
  }
  const double b = std::sqrt(1.0 - e * e), den = 1.0 - e * std::cos(E);
  return vec({std::cos(E) - e, b * std::sin(E), -std::sin(E) / den, b * std::cos(E) / den});
}

double kepler_error(double e, double tol) {
  FunctionSystem sys(4, [](double, const StateVector& x, StateVector& d) {
    const double r = std::hypot(x[0], x[1]), r3 = r * r * r;
    d[0] = x[2];
    d[1] = x[3];
    d[2] = -x[0] / r3;
    d[3] = -x[1] / r3;
  });
  StepperOptions opts;
  opts.rtol = opts.atol = tol;
  const hsuv::OdeSolution sol =
      hsuv::solve<Dop853>(sys, 0.0, vec({1.0 - e, 0.0, 0.0, std::sqrt((1 + e) / (1 - e))}), 20.0, opts);
  EXPECT_EQ(sol.result.status, IntegrationStatus::Success) << sol.result.message;
  double err = 0.0;
  for (std::size_t k = 0; k < sol.t.size(); ++k)
    err = std::max(err, (sol.x[k] - kepler_exact(e, sol.t[k])).cwiseAbs().maxCoeff());
  return err;
}

// DETEST D1-D5 over [0, 20]: tolerance proportionality and a tight error at 1e-12.
TEST(Dop853, KeplerOrbits) {
  for (double e : {0.1, 0.3, 0.5, 0.7, 0.9}) {
    const double err_8 = kepler_error(e, 1e-8), err_11 = kepler_error(e, 1e-11);
    EXPECT_LT(100.0 * err_11, err_8) << "e = " << e;
    EXPECT_LT(err_11, 1e-7) << "e = " << e;
  }
}

// The Arenstorf orbit ([HNW] II.0, eq. (0.1)): a periodic restricted three-body orbit with the
// period below; the solution returns to its start.
TEST(Dop853, ArenstorfOrbitReturnsToStart) {
  const double mu = 0.012277471, mu1 = 1.0 - mu;
  const double period = 17.0652165601579625588917206249;
  FunctionSystem sys(4, [mu, mu1](double, const StateVector& y, StateVector& d) {
    const double d1 = std::pow((y[0] + mu) * (y[0] + mu) + y[1] * y[1], 1.5);
    const double d2 = std::pow((y[0] - mu1) * (y[0] - mu1) + y[1] * y[1], 1.5);
    d[0] = y[2];
    d[1] = y[3];
    d[2] = y[0] + 2.0 * y[3] - mu1 * (y[0] + mu) / d1 - mu * (y[0] - mu1) / d2;
    d[3] = y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - mu * y[1] / d2;
  });
  const StateVector y0 = vec({0.994, 0.0, 0.0, -2.00158510637908252240537862224});
  double previous = std::numeric_limits<double>::infinity();
  for (double tol : {1e-8, 1e-10, 1e-12}) {
    StepperOptions opts;
    opts.rtol = opts.atol = tol;
    Dop853 stepper;
    const hsuv::IntegrationResult r = hsuv::integrate(stepper, sys, 0.0, y0, period, opts);
    ASSERT_EQ(r.status, IntegrationStatus::Success) << r.message;
    EXPECT_EQ(stepper.t(), period);
    const double err = (stepper.x() - y0).cwiseAbs().maxCoeff();
    EXPECT_LT(err, previous / 20.0) << "tol " << tol;
    if (tol == 1e-12) EXPECT_LT(err, 1e-8);
    // 11 stages per trial, f(t + h, y1) per accepted step, f(t0, y0) and the starting-step probe.
    EXPECT_EQ(r.n_rhs, 11 * (r.n_steps + r.n_rejected) + r.n_steps + 2);
    EXPECT_GT(r.n_rejected, 0);  // the orbit needs real step-size control
    previous = err;
  }
}

// ---- Events ---------------------------------------------------------------------------------------

/// Level crossings of A3's exp(sin t) = level, located on the dense output; the exact times
/// solve sin t = log(level).
TEST(Dop853, EventsLocatedOnTheDenseOutput) {
  const double level = 1.5, theta = std::asin(std::log(level));
  for (bool record_only : {true, false}) {
    FunctionSystem sys = a3_system();
    FunctionSystem::Event ev;
    ev.g = [level](double, const StateVector& x) { return x[0] - level; };
    ev.record_only = record_only;
    sys.events.push_back(ev);
    StepperOptions opts;
    opts.rtol = opts.atol = 1e-12;
    const hsuv::OdeSolution sol = hsuv::solve<Dop853>(sys, 0.0, vec({1.0}), 20.0, opts);
    ASSERT_EQ(sol.result.status, IntegrationStatus::Success) << sol.result.message;
    std::vector<double> exact;
    for (int k = 0; k < 4; ++k) {
      exact.push_back(theta + 2.0 * kPi * k);
      exact.push_back(kPi - theta + 2.0 * kPi * k);
    }
    exact.erase(std::remove_if(exact.begin(), exact.end(), [](double t) { return t > 20.0; }), exact.end());
    ASSERT_EQ(sol.events.size(), exact.size()) << "record_only " << record_only;
    for (std::size_t k = 0; k < exact.size(); ++k) {
      EXPECT_NEAR(sol.events[k].t, exact[k], 2e-10) << k;
      EXPECT_EQ(sol.events[k].direction, k % 2 == 0 ? +1 : -1);
      EXPECT_NEAR(sol.events[k].x[0], level, 2e-10);
    }
  }
}

constexpr double kGravity = 9.81;

/// Ball dropped from 10 m, bouncing with restitution 0.8 (Restart with a jump), stopped at the
/// fourth impact.
struct Ball : hsuv::SystemBase {
  int impacts = 0;
  int dim() const { return 2; }
  void rhs(double, const StateVector& x, StateVector& d) {
    d[0] = x[1];
    d[1] = -kGravity;
  }
  int num_events() const { return 1; }
  void event_values(double, const StateVector& x, double* g) const { g[0] = x[0]; }
  int event_direction(int) const { return -1; }
  EventAction on_event(int, double, StateVector& x, int) {
    if (++impacts == 4) return EventAction::Stop;
    x[1] = -0.8 * x[1];
    return EventAction::Restart;
  }
};

TEST(Dop853, BouncingBallRestartAndTerminalEvent) {
  Ball ball;
  Dop853 stepper;
  const hsuv::IntegrationResult r = hsuv::integrate(stepper, ball, 0.0, vec({10.0, 0.0}), 100.0, StepperOptions{});
  ASSERT_EQ(r.status, IntegrationStatus::TerminalEvent) << r.message;
  // Impacts at T1 = sqrt(2 h0 / g), then every 2 v_k / g with v_k = 0.8^k g T1.
  const double t1 = std::sqrt(2.0 * 10.0 / kGravity);
  const double t4 = t1 + 2.0 * t1 * (0.8 + 0.64 + 0.512);
  EXPECT_NEAR(r.t, t4, 1e-9);
  EXPECT_NEAR(stepper.x()[0], 0.0, 1e-9);
  EXPECT_EQ(ball.impacts, 4);
}

// ---- Guards -------------------------------------------------------------------------------------

TEST(Dop853, BlowUpStopsWithAMessage) {
  FunctionSystem sys(1, [](double, const StateVector& x, StateVector& d) { d[0] = x[0] * x[0]; });
  Dop853 stepper;
  const hsuv::IntegrationResult r = hsuv::integrate(stepper, sys, 0.0, vec({1.0}), 2.0, StepperOptions{});
  EXPECT_NE(r.status, IntegrationStatus::Success);
  EXPECT_NEAR(r.t, 1.0, 1e-3);  // y = 1 / (1 - t) blows up at t = 1
  EXPECT_LT(r.n_steps, 100000);
  EXPECT_NE(r.message.find("DOP853"), std::string::npos) << r.message;
}

TEST(Dop853, NaNRightHandSideIsRejectedThenReported) {
  FunctionSystem sys(1, [](double t, const StateVector&, StateVector& d) {
    d[0] = t < 0.5 ? 1.0 : std::numeric_limits<double>::quiet_NaN();
  });
  Dop853 stepper;
  const hsuv::IntegrationResult r = hsuv::integrate(stepper, sys, 0.0, vec({0.0}), 1.0, StepperOptions{});
  EXPECT_EQ(r.status, IntegrationStatus::NonFiniteState) << r.message;
  EXPECT_LE(r.t, 0.5);
  EXPECT_TRUE(std::isfinite(stepper.x()[0]));
}

// x' = -sign(x) chatters at x = 0 from t = 0.5 on: the steps collapse to ~ atol and the run
// stops as Stalled soon after, not after max_steps.
TEST(Dop853, ChatterIsStalled) {
  FunctionSystem sys(1, [](double, const StateVector& x, StateVector& d) { d[0] = x[0] > 0 ? -1.0 : 1.0; });
  StepperOptions opts;
  opts.rtol = opts.atol = 1e-12;
  Dop853 stepper;
  const hsuv::IntegrationResult r = hsuv::integrate(stepper, sys, 0.0, vec({0.5}), 1.0, opts);
  ASSERT_EQ(r.status, IntegrationStatus::Stalled) << r.message;
  EXPECT_GE(r.t, 0.5 - 1e-6);
  EXPECT_LT(r.t, 0.6);
  EXPECT_LT(r.n_steps, opts.stall_steps + 1000);
  EXPECT_NE(r.message.find("stalled"), std::string::npos);
}

TEST(Dop853, InterruptStopsTheRun) {
  FunctionSystem sys = a3_system();
  hsuv::Interrupt interrupt;
  interrupt.request();
  StepperOptions opts;
  opts.interrupt = &interrupt;
  Dop853 stepper;
  const hsuv::IntegrationResult r = hsuv::integrate(stepper, sys, 0.0, vec({1.0}), 10.0, opts);
  EXPECT_EQ(r.status, IntegrationStatus::Interrupted);
}

// ---- The water-exit closed loop -------------------------------------------------------------------

hsuv::SimulationResult paper_fig2_run(hsuv::IntegratorKind integrator, double rtol) {
  hsuv::ScenarioConfig cfg = hsuv::scenarios::paper_fig2();
  cfg.options.integrator = integrator;
  cfg.options.rtol = rtol;
  cfg.options.atol = rtol * 1e-2;
  return hsuv::make_simulator(cfg).run(cfg.x0);
}

// The surface events of paper-fig2 under DOP853 at rtol 1e-10 match DOPRI5 at 1e-12 (events
// located on the 7th-order dense output, regime changes re-stepped exactly), with fewer
// right-hand sides than DOPRI5 at the same tolerance.
TEST(Dop853, WaterExitEventsMatchDopri5) {
  const hsuv::SimulationResult ref = paper_fig2_run(hsuv::IntegratorKind::Dopri5, 1e-12);
  const hsuv::SimulationResult d8 = paper_fig2_run(hsuv::IntegratorKind::Dop853, 1e-10);
  const hsuv::SimulationResult d5 = paper_fig2_run(hsuv::IntegratorKind::Dopri5, 1e-10);
  ASSERT_TRUE(ref.ok()) << ref.message;
  ASSERT_TRUE(d8.ok()) << d8.message;
  ASSERT_EQ(d8.events.size(), ref.events.size());
  ASSERT_GT(ref.events.size(), 0u);
  for (std::size_t k = 0; k < ref.events.size(); ++k) {
    EXPECT_EQ(d8.events[k].name, ref.events[k].name);
    EXPECT_NEAR(d8.events[k].t, ref.events[k].t, 1e-8) << ref.events[k].name;
    EXPECT_LT((d8.events[k].state - ref.events[k].state).cwiseAbs().maxCoeff(), 1e-7) << ref.events[k].name;
  }
  const Eigen::Index last = ref.log.rows() - 1;
  EXPECT_LT((d8.log.row(d8.log.rows() - 1) - ref.log.row(last)).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(d8.n_rhs, d5.n_rhs);
}

}  // namespace
