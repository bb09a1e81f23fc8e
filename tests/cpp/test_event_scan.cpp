// The event scan's documented mechanics, each against a hand-built case:
//  * the Illinois method (modified regula falsi) converges superlinearly on a convex function,
//    where plain regula falsi keeps one end and converges only linearly;
//  * the m interior check points are equally spaced: two crossings in one step that a check
//    point separates are both found;
//  * the scan shortcut skips a step only if |g(t_prev)| + |g(t)| > 2 R h (R a bound of |dg/dt|):
//    a dip through zero inside one step with smaller end values is still scanned.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hsuv/integrators.hpp"

using namespace hsuv;

TEST(EventScan, IllinoisConvergesSuperlinearly) {
  // exp(t) - c on [0, 3] is convex: regula falsi would keep the right end for ever; log(1 + t) - c
  // is concave: it would keep the left end. The Illinois halving of the kept end's value makes
  // both converge superlinearly.
  for (bool convex : {true, false}) {
    for (double c : {0.3, 0.7, 1.1, 1.3}) {
      int calls = 0;
      auto f = [convex, c](double t) { return convex ? std::exp(t) - 1.0 - c : std::log1p(t) - c; };
      auto g = [&](double t) {
        ++calls;
        return f(t);
      };
      const double root = convex ? std::log1p(c) : std::expm1(c);
      const double t = detail::bracket_root(g, 0.0, f(0.0), 3.0, f(3.0), 1e-12);
      EXPECT_GE(t, root - 1e-15);
      EXPECT_LE(t, root + 1e-12 + 1e-15);
      // order ~1.44 (Dowell and Jarratt): ~10 evaluations from a bracket of width 3 to 1e-12
      EXPECT_LE(calls, 16) << convex << " " << c;
    }
  }
}

TEST(EventScan, TwoCrossingsSeparatedByACheckPointAreBothFound) {
  // One RK4 step over [0, 1] (x' = 1, exact); g = (x - 0.7)(x - 0.9) changes sign twice inside
  // it. With 4 equally spaced interior points (0.2, ..., 0.8) the point 0.8 separates the roots.
  FunctionSystem::Event ev;
  ev.g = [](double, const StateVector& x) { return (x[0] - 0.7) * (x[0] - 0.9); };
  FunctionSystem sys(1, [](double, const StateVector&, StateVector& dx) { dx[0] = 1.0; }, {ev});
  StepperOptions o;
  o.dt = 1.0;
  o.event_interior_checks = 4;
  StateVector x0(1);
  x0[0] = 0.0;
  const OdeSolution sol = solve<Rk4>(sys, 0.0, x0, 1.0, o);
  ASSERT_EQ(sol.result.status, IntegrationStatus::Success);
  ASSERT_EQ(sol.events.size(), 2u);
  EXPECT_NEAR(sol.events[0].t, 0.7, 1e-11);
  EXPECT_EQ(sol.events[0].direction, -1);
  EXPECT_NEAR(sol.events[1].t, 0.9, 1e-11);
  EXPECT_EQ(sol.events[1].direction, +1);
}

namespace {
/// g = cos(2 pi t) over one step [0, 1]: +1 at both ends, two roots inside; |dg/dt| <= 2 pi.
struct DipSystem : SystemBase {
  std::vector<double> found;
  int dim() const { return 1; }
  void rhs(double, const StateVector&, StateVector& dx) { dx[0] = 0.0; }
  int num_events() const { return 1; }
  void event_values(double t, const StateVector&, double* g) const { g[0] = std::cos(2.0 * M_PI * t); }
  template <class Stepper>
  bool event_rate_bounds(const Stepper&, double* R) const {
    R[0] = 2.0 * M_PI;
    return true;
  }
  EventAction on_event(int, double t, StateVector&, int) {
    found.push_back(t);
    return EventAction::Continue;
  }
};
}  // namespace

TEST(EventScan, ShortcutDoesNotSkipADipThroughZero) {
  // |g(0)| + |g(1)| = 2 < 2 R h = 4 pi: the step must be scanned, and both roots found.
  for (bool shortcut : {true, false}) {
    DipSystem sys;
    StepperOptions o;
    o.dt = 1.0;
    o.event_scan_shortcut = shortcut;
    StateVector x0(1);
    x0[0] = 0.0;
    Rk4 stepper;
    const IntegrationResult r = integrate(stepper, sys, 0.0, x0, 1.0, o);
    ASSERT_EQ(r.status, IntegrationStatus::Success);
    ASSERT_EQ(sys.found.size(), 2u) << shortcut;
    EXPECT_NEAR(sys.found[0], 0.25, 1e-11);
    EXPECT_NEAR(sys.found[1], 0.75, 1e-11);
    EXPECT_EQ(r.n_event_scans, 1);
  }
}

TEST(EventScan, RootExactlyAtAStepEndIsFoundOnce) {
  // x' = 1 by RK4 steps of 0.25: x is exactly 0.25 k, so g = x - 1 is exactly 0 at the end of
  // the fourth step. The crossing (g from < 0 to 0) counts in (a, b]; the next step starts at
  // g = 0, which does not count again.
  for (int direction : {+1, -1}) {
    FunctionSystem::Event ev;
    ev.g = [direction](double, const StateVector& x) { return direction * (x[0] - 1.0); };
    FunctionSystem sys(1, [](double, const StateVector&, StateVector& dx) { dx[0] = 1.0; }, {ev});
    StepperOptions o;
    o.dt = 0.25;
    StateVector x0(1);
    x0[0] = 0.0;
    const OdeSolution sol = solve<Rk4>(sys, 0.0, x0, 2.0, o);
    ASSERT_EQ(sol.result.status, IntegrationStatus::Success);
    ASSERT_EQ(sol.events.size(), 1u) << direction;
    EXPECT_EQ(sol.events[0].t, 1.0);
    EXPECT_EQ(sol.events[0].direction, direction);
  }
}
