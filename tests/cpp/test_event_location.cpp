// Event location to event_tol against analytic roots: x' = 1 (every Runge-Kutta step and its
// dense output are exact), g = exp(x) - c, so the root is ln(c) exactly and the located time may
// differ from it only by the tolerance (a bracket of width <= event_tol on the post-crossing
// side) and round-off. Large steps make the Illinois iteration do the work.
#include <gtest/gtest.h>

#include <cmath>

#include "hsuv/integrators.hpp"

using namespace hsuv;

namespace {

/// g: exp(x) - c (simple root ln c) or (x - ln c)^3 (a triple root: the Illinois steps
/// converge only linearly there, so the tolerance decides where the location stops).
template <class Stepper>
double located(double c, int direction, double event_tol, double step, bool triple = false) {
  FunctionSystem::Event ev;
  const double root = std::log(c);
  ev.g = [c, direction, triple, root](double, const StateVector& x) {
    const double d = x[0] - root;
    return direction * (triple ? d * d * d : std::exp(x[0]) - c);
  };
  ev.action = EventAction::Stop;
  FunctionSystem sys(1, [](double, const StateVector&, StateVector& dx) { dx[0] = 1.0; }, {ev});
  StepperOptions o;
  o.event_tol = event_tol;
  o.dt = step;
  o.h_init = step;
  o.h_max = step;
  StateVector x0(1);
  x0[0] = 0.0;
  Stepper stepper;
  const IntegrationResult r = integrate(stepper, sys, 0.0, x0, 10.0, o);
  EXPECT_EQ(r.status, IntegrationStatus::TerminalEvent) << r.message;
  return r.t;
}

}  // namespace

TEST(EventLocation, AnalyticRootsToTheTolerance) {
  for (double tol : {1e-12, 1e-10, 1e-9}) {
    double worst = 0.0;
    for (int i = 0; i < 40; ++i) {
      const double c = 1.3 + 0.37 * i;  // roots ln(1.3) .. ln(15.7): inside steps, off the grid
      const double root = std::log(c);
      for (int dir : {+1, -1}) {
        for (double t : {located<Dopri5>(c, dir, tol, 0.7), located<Rk4>(c, dir, tol, 0.45),
                         located<Dopri5>(c, dir, tol, 0.7, true), located<Rk4>(c, dir, tol, 0.45, true)}) {
          const double slack = 8.0 * std::numeric_limits<double>::epsilon() * root;
          EXPECT_GE(t, root - slack) << c;  // the post-crossing side
          EXPECT_LE(t, root + tol + slack) << c;
          worst = std::max(worst, std::abs(t - root));
        }
      }
    }
    std::printf("event_tol %.0e: worst |t - root| %.3g\n", tol, worst);
  }
}
