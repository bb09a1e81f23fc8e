// DOPRI5's error norm and step-size controller against an independent transcription of Hairer's
// DOPRI5 (Hairer, Norsett, Wanner, Solving ODEs I, 2nd ed.: Table II.5.2 for the method, (II.4.11)
// for the error norm, the "starting step size" algorithm of II.4, and the stabilised (PI)
// step-size control of vol. II, IV.2 as in the Fortran code DOPRI5):
//   sc_i  = atol + rtol * max(|y0_i|, |y1_i|),  err = sqrt(1/n sum ((y1_i - yhat1_i) / sc_i)^2),
//   fac11 = err^(0.2 - 0.75 beta), fac = fac11 / facold^beta / safe, clipped to [1/10, 1/0.2],
//   h_new = h / fac; accept if err <= 1 (facold = max(err, 1e-4); no growth right after a
//   rejection), else h_new = h / min(1/0.2, fac11 / safe); beta = 0.04, safe = 0.9;
//   the last step is stretched by up to 1 % to land on t_end.
// The reference below is written from these formulas (its own tableau, y1 and yhat1 formed
// separately), not from integrators.hpp, and the step sequences must agree exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "hsuv/integrators.hpp"

using namespace hsuv;

namespace {

using Vec = std::vector<double>;
using Rhs = std::function<void(double, const Vec&, Vec&)>;

struct ReferenceOptions {
  double rtol, atol, h_init;  // h_init = 0: the starting-step algorithm
};

struct ReferenceRun {
  std::vector<double> t_accepted;  // after each accepted step
  std::vector<double> h_accepted;
  long n_rejected = 0;
  long rejected_before_first_accept = 0;
  double first_err = 0.0;          // err of the first trial
  double h_next_after_first = 0.0; // proposal after the first trial (accepted or not)
};

// Dormand-Prince 5(4), [HNW] Table II.5.2: c, a, b (5th order, propagated), bhat (4th order).
constexpr double C[7] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0, 1.0};
const double A[7][6] = {{0, 0, 0, 0, 0, 0},
                        {1.0 / 5, 0, 0, 0, 0, 0},
                        {3.0 / 40, 9.0 / 40, 0, 0, 0, 0},
                        {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0, 0},
                        {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0, 0},
                        {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656, 0},
                        {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}};
constexpr double B[7] = {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84, 0};
constexpr double BHAT[7] = {5179.0 / 57600, 0, 7571.0 / 16695, 393.0 / 640, -92097.0 / 339200, 187.0 / 2100,
                            1.0 / 40};

/// One trial step: y1 (5th order) and the error norm of [HNW] (II.4.11) with max(|y0|, |y1|).
double trial(const Rhs& f, double t, const Vec& y0, double h, const ReferenceOptions& o, Vec& y1) {
  const std::size_t n = y0.size();
  std::vector<Vec> k(7, Vec(n));
  Vec stage(n);
  for (int s = 0; s < 7; ++s) {
    for (std::size_t i = 0; i < n; ++i) {
      double acc = 0.0;
      for (int j = 0; j < s; ++j) acc += A[s][j] * k[j][i];
      stage[i] = y0[i] + h * acc;
    }
    f(t + C[s] * h, stage, k[s]);
  }
  y1.assign(n, 0.0);
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double b = 0.0, bh = 0.0;
    for (int j = 0; j < 7; ++j) {
      b += B[j] * k[j][i];
      bh += BHAT[j] * k[j][i];
    }
    double e = 0.0;  // y1 - yhat1 = h sum (b_j - bhat_j) k_j, formed without cancellation
    for (int j = 0; j < 7; ++j) e += (B[j] - BHAT[j]) * k[j][i];
    (void)bh;
    y1[i] = y0[i] + h * b;
    const double sc = o.atol + o.rtol * std::max(std::abs(y0[i]), std::abs(y1[i]));
    sum += (h * e / sc) * (h * e / sc);
  }
  return std::sqrt(sum / static_cast<double>(n));
}

double rms(const Vec& v, const Vec& sc) {
  double s = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) s += (v[i] / sc[i]) * (v[i] / sc[i]);
  return std::sqrt(s / static_cast<double>(v.size()));
}

/// [HNW] II.4, starting step size (Hairer's HINIT, order 5, no h_max).
double starting_step(const Rhs& f, double t, const Vec& y0, const ReferenceOptions& o) {
  const std::size_t n = y0.size();
  Vec sc(n), f0(n), f1(n), y1(n), df(n);
  for (std::size_t i = 0; i < n; ++i) sc[i] = o.atol + o.rtol * std::abs(y0[i]);
  f(t, y0, f0);
  const double d0 = rms(y0, sc), d1 = rms(f0, sc);
  const double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
  for (std::size_t i = 0; i < n; ++i) y1[i] = y0[i] + h0 * f0[i];
  f(t + h0, y1, f1);
  for (std::size_t i = 0; i < n; ++i) df[i] = f1[i] - f0[i];
  const double d2 = rms(df, sc) / h0;
  const double dm = std::max(d1, d2);
  const double h1 = dm <= 1e-15 ? std::max(1e-6, h0 * 1e-3) : std::pow(0.01 / dm, 1.0 / 5.0);
  return std::min(100.0 * h0, h1);
}

ReferenceRun reference(const Rhs& f, double t0, Vec y, double t_end, const ReferenceOptions& o) {
  const double beta = 0.04, expo1 = 0.2 - beta * 0.75, safe = 0.9, facc1 = 1.0 / 0.2, facc2 = 1.0 / 10.0;
  ReferenceRun run;
  double t = t0, facold = 1e-4;
  double h = o.h_init > 0.0 ? o.h_init : starting_step(f, t0, y, o);
  bool reject = false, first = true;
  Vec y1;
  while (t < t_end) {
    bool last = false;
    if (t + 1.01 * h - t_end >= 0.0) {
      h = t_end - t;
      last = true;
    }
    const double err = trial(f, t, y, h, o, y1);
    const double fac11 = std::pow(err, expo1);
    if (err <= 1.0) {
      double fac = fac11 / std::pow(facold, beta);
      fac = std::max(facc2, std::min(facc1, fac / safe));
      double hnew = h / fac;
      facold = std::max(err, 1e-4);
      if (reject) hnew = std::min(hnew, h);
      reject = false;
      t = last ? t_end : t + h;
      y = y1;
      run.t_accepted.push_back(t);
      run.h_accepted.push_back(h);
      if (first) run.first_err = err, run.h_next_after_first = hnew;
      h = hnew;
    } else {
      const double hnew = h / std::min(facc1, fac11 / safe);
      reject = true;
      ++run.n_rejected;
      if (run.t_accepted.empty()) ++run.rejected_before_first_accept;
      if (first) run.first_err = err, run.h_next_after_first = hnew;
      h = hnew;
    }
    first = false;
  }
  return run;
}

struct Problem {
  int n;
  Rhs f;
};

FunctionSystem system_of(const Problem& p) {
  return FunctionSystem(p.n, [f = p.f, n = p.n](double t, const StateVector& x, StateVector& dx) {
    Vec xv(x.data(), x.data() + n), dv(static_cast<std::size_t>(n));
    f(t, xv, dv);
    for (int i = 0; i < n; ++i) dx[i] = dv[static_cast<std::size_t>(i)];
  });
}

StateVector state_of(const Vec& v) {
  StateVector x(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) x[static_cast<Eigen::Index>(i)] = v[i];
  return x;
}

/// The accepted points and counts of hsuv's Dopri5 must be the reference's.
void expect_same_sequence(const Problem& p, const Vec& y0, double t_end, const ReferenceOptions& o) {
  const ReferenceRun ref = reference(p.f, 0.0, y0, t_end, o);
  FunctionSystem sys = system_of(p);
  StepperOptions opts;
  opts.rtol = o.rtol;
  opts.atol = o.atol;
  opts.h_init = o.h_init;
  opts.event_scan_shortcut = false;
  const OdeSolution sol = solve<Dopri5>(sys, 0.0, state_of(y0), t_end, opts);
  ASSERT_EQ(sol.result.status, IntegrationStatus::Success);
  EXPECT_EQ(sol.result.n_steps, static_cast<long>(ref.t_accepted.size()));
  EXPECT_EQ(sol.result.n_rejected, ref.n_rejected);
  ASSERT_EQ(sol.t.size(), ref.t_accepted.size() + 1);  // t0 first
  // Accepted times agree to round-off amplified by the controller (an error estimate near
  // round-off level is noise in both codes); a changed constant moves them by >= 1e-3.
  for (std::size_t k = 0; k < std::min(ref.t_accepted.size(), sol.t.size() - 1); ++k)
    ASSERT_NEAR(sol.t[k + 1], ref.t_accepted[k], 1e-7 * std::abs(ref.t_accepted[k])) << k;
}

// Arenstorf orbit ([HNW] II.0, (0.1)): many rejections, strongly varying step sizes.
Problem arenstorf() {
  return {4, [](double, const Vec& y, Vec& d) {
            const double mu = 0.012277471, mup = 1.0 - mu;
            const double d1 = std::pow((y[0] + mu) * (y[0] + mu) + y[1] * y[1], 1.5);
            const double d2 = std::pow((y[0] - mup) * (y[0] - mup) + y[1] * y[1], 1.5);
            d[0] = y[2];
            d[1] = y[3];
            d[2] = y[0] + 2.0 * y[3] - mup * (y[0] + mu) / d1 - mu * (y[0] - mup) / d2;
            d[3] = y[1] - 2.0 * y[2] - mup * y[1] / d1 - mu * y[1] / d2;
          }};
}
const Vec kArenstorfY0 = {0.994, 0.0, 0.0, -2.00158510637908252240537862224};

// Exponential growth: |y1| > |y0| in every step, so the scale's max(|y0|, |y1|) matters.
Problem growth(double lambda) {
  return {2, [lambda](double t, const Vec& y, Vec& d) {
            d[0] = lambda * y[0];
            d[1] = std::cos(3.0 * t) * y[1];
          }};
}

// A right-hand side with a jump at t = 1.234: the step across it is rejected several times, and
// a retry that ends before the jump has a tiny error; the controller must then not grow the step
// ([HNW]: no increase right after a rejection).
Problem jump() {
  return {2, [](double t, const Vec& y, Vec& d) {
            d[0] = t < 1.234 ? 0.5 * y[0] : -3.0 * y[0];
            d[1] = -y[1];
          }};
}

}  // namespace

TEST(Dopri5Controller, ErrorNormAndOneAcceptedUpdate) {
  // y' = 5 y over h = 0.2: y grows by e, the norm's scale is rtol * |y1| (atol negligible).
  const Problem p = growth(5.0);
  const ReferenceOptions o{1e-3, 1e-12, 0.05};
  Vec y1;
  const double err = trial(p.f, 0.0, {1.0, 1.0}, o.h_init, o, y1);
  ASSERT_LT(err, 1.0);  // accepted at the first trial
  const ReferenceRun ref = reference(p.f, 0.0, {1.0, 1.0}, o.h_init, o);  // one step to t = h
  FunctionSystem sys = system_of(p);
  StepperOptions opts;
  opts.rtol = o.rtol;
  opts.atol = o.atol;
  opts.h_init = o.h_init;
  Dopri5 stepper;
  stepper.reset(sys, 0.0, state_of({1.0, 1.0}), opts);
  ASSERT_EQ(stepper.step(sys, 10.0), IntegrationStatus::Success);
  EXPECT_EQ(stepper.n_rejected(), 0);
  EXPECT_EQ(stepper.h(), o.h_init);
  // the controller's proposal h / clip(err^alpha / 1e-4^beta / 0.9, 0.1, 5)
  const double fac = std::clamp(std::pow(err, 0.2 - 0.75 * 0.04) / std::pow(1e-4, 0.04) / 0.9, 0.1, 5.0);
  EXPECT_NEAR(stepper.h_next(), o.h_init / fac, 1e-10 * o.h_init);
  EXPECT_NEAR(stepper.h_next(), ref.h_next_after_first, 1e-10 * o.h_init);
  // with the scale |y0| alone the error would be e^(0.25) times larger: the proposal differs
  const double fac_y0 = std::clamp(std::pow(err * std::exp(0.25), 0.17) / std::pow(1e-4, 0.04) / 0.9, 0.1, 5.0);
  EXPECT_GT(std::abs(o.h_init / fac_y0 - stepper.h_next()), 1e-3 * o.h_init);
}

TEST(Dopri5Controller, OneRejectedTrialShrinksTheStepAsHairer) {
  const Problem p = growth(5.0);
  const ReferenceOptions o{1e-8, 1e-12, 0.2};
  Vec y1;
  const double err = trial(p.f, 0.0, {1.0, 1.0}, o.h_init, o, y1);
  ASSERT_GT(err, 1.0);
  const double h_retry = o.h_init / std::min(5.0, std::pow(err, 0.17) / 0.9);
  const ReferenceRun ref = reference(p.f, 0.0, {1.0, 1.0}, 1.0, o);
  EXPECT_NEAR(ref.h_next_after_first, h_retry, 1e-14);
  FunctionSystem sys = system_of(p);
  StepperOptions opts;
  opts.rtol = o.rtol;
  opts.atol = o.atol;
  opts.h_init = o.h_init;
  Dopri5 stepper;
  stepper.reset(sys, 0.0, state_of({1.0, 1.0}), opts);
  ASSERT_EQ(stepper.step(sys, 10.0), IntegrationStatus::Success);
  EXPECT_GE(stepper.n_rejected(), 1);
  ASSERT_GE(ref.t_accepted.size(), 1u);
  EXPECT_EQ(stepper.n_rejected(), ref.rejected_before_first_accept);
  EXPECT_NEAR(stepper.h(), ref.h_accepted[0], 1e-10 * ref.h_accepted[0]);
}

TEST(Dopri5Controller, ArenstorfStepSequenceMatchesHairer) {
  expect_same_sequence(arenstorf(), kArenstorfY0, 17.0652165601579625588917206249, {1e-6, 1e-9, 1e-4});
  expect_same_sequence(arenstorf(), kArenstorfY0, 17.0652165601579625588917206249, {1e-8, 1e-8, 1e-3});
}

TEST(Dopri5Controller, GrowthStepSequenceMatchesHairer) {
  // a tiny first step: errors far below 1e-4 (the PI memory's floor) while the step grows
  expect_same_sequence(growth(3.0), {1.0, 1.0}, 4.0, {1e-7, 1e-12, 1e-6});
  expect_same_sequence(growth(-2.0), {1.0, 2.0}, 6.0, {1e-5, 1e-8, 1e-3});
}

TEST(Dopri5Controller, StepSequenceAcrossAJumpMatchesHairer) {
  const ReferenceRun ref = reference(jump().f, 0.0, {1.0, 1.0}, 3.0, {1e-6, 1e-9, 1e-3});
  ASSERT_GE(ref.n_rejected, 2);
  expect_same_sequence(jump(), {1.0, 1.0}, 3.0, {1e-6, 1e-9, 1e-3});
}

TEST(Dopri5Controller, AutomaticStartingStepMatchesHairer) {
  // lambda = 50, rtol 1e-4: the starting step is bounded by 100 h0 (not by h1)
  expect_same_sequence(growth(50.0), {1.0, 1.0}, 0.3, {1e-4, 1e-12, 0.0});
  expect_same_sequence(arenstorf(), kArenstorfY0, 5.0, {1e-6, 1e-9, 0.0});
}
