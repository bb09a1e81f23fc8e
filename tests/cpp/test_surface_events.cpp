// The closed loop's event-rate bounds against a case built to need them: a slow, coasting
// vehicle just above the surface, swinging through the vertical at 20 rad/s, whose tail dips
// into the water and out again within one RK4 step. At both ends of that step every hull point
// is above the surface, so only the scan of the step's interior sees the dip; the scan shortcut
// may skip a step only when the bound |dg/dt| <= |x0'| + (L/2)|theta'| rules a dip out. With the
// shortcut on, the events must be exactly those of the full scan, and the dip's two tail events
// must be found.
#include <gtest/gtest.h>

#include <cmath>

#include "hsuv/scenario.hpp"

using namespace hsuv;

namespace {
SimulationResult dip_run(bool shortcut) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.controller.kind = ControllerKind::OpenLoop;
  c.controller.open_loop_elevator = 0.0;
  // a coasting body with its centre of mass on the reference point (no centripetal term
  // xc omega^2) and no added pitch acceleration: the vertical speed stays small during the step
  for (VehicleParams* v : {&c.vehicle, &c.plant_vehicle}) {
    v->thrust = Thrust::constant(0.0);
    v->xc = 0.0;
    v->yc = 0.0;
  }
  c.perturbation = Perturbation{};
  const double omega = 20.0, dt = 0.1;  // theta sweeps -1 .. 1 rad in the first step
  c.x0 << 0.05, 0.5 * M_PI, omega, -0.5 * omega * dt, 2.8, 0.0;  // centre 2.8 m up, L = 6 m
  c.options.v_min = 0.01;  // a slow body: the body-frame velocity's turning stays small in a step
  c.options.integrator = IntegratorKind::Rk4;
  c.options.dt = dt;
  c.options.t_end = 2 * dt;
  c.options.event_scan_shortcut = shortcut;
  return make_simulator(c).run(c.x0);
}
}  // namespace

TEST(SurfaceEvents, ShortcutFindsATailDipInsideOneStep) {
  const ScenarioConfig c = scenarios::paper_fig3();
  ASSERT_EQ(c.vehicle.L, 6.0);
  ASSERT_EQ(c.environment.x_s, 0.0);
  // the geometry: tail height 2.8 - 3 |cos(theta)| is > 0 at theta = -1 and +1, < 0 at 0
  ASSERT_GT(2.8 - 3.0 * std::cos(1.0), 1.0);
  const SimulationResult full = dip_run(false), fast = dip_run(true);
  ASSERT_GE(full.events.size(), 2u);
  EXPECT_EQ(full.events[0].name, "tail_reenters");
  EXPECT_EQ(full.events[1].name, "tail_leaves_surface");
  EXPECT_LT(full.events[1].t, 0.1);  // both inside the first step
  ASSERT_EQ(fast.events.size(), full.events.size());
  for (std::size_t i = 0; i < full.events.size(); ++i) {
    EXPECT_EQ(fast.events[i].name, full.events[i].name) << i;
    EXPECT_EQ(fast.events[i].t, full.events[i].t) << i;
  }
  EXPECT_EQ(fast.status, full.status);
}
