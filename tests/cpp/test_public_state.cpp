// Model::derivatives works in the public state [v, alpha, omega, theta, x0, y0]; the simulator
// integrates the body state [v_x, v_y, ...]. The two formulations must give the same motion:
// an RK4 integration of Model::derivatives written here (fine step) against an open-loop
// Simulator run with the same elevator, deep under water (one fixed medium, no events).
#include <gtest/gtest.h>

#include <cmath>

#include "hsuv/scenario.hpp"

using namespace hsuv;

TEST(PublicState, DerivativesIntegrateToTheSimulatorsMotion) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.controller.kind = ControllerKind::OpenLoop;
  c.controller.open_loop_elevator = 0.05;
  c.perturbation = Perturbation{};
  c.x0 << 25.0, 0.08, 0.3, 0.6, -200.0, 0.0;  // deep: submerged throughout
  c.options.t_end = 1.0;
  c.options.dt = 1e-4;
  const SimulationResult r = make_simulator(c).run(c.x0);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_TRUE(r.events.empty());
  const auto last = r.log.row(r.log.rows() - 1);
  const Vector6 sim_final(
      (Vector6() << last[column::v], last[column::alpha], last[column::omega], last[column::theta], last[column::x0],
       last[column::y0]).finished());

  const Model plant(c.plant_vehicle, c.environment, c.model);
  Vector6 x = c.x0;
  const double h = 1e-4;
  for (int k = 0; k < 10000; ++k) {
    const double t = k * h;
    const Vector6 k1 = plant.derivatives(t, x, 0.05);
    const Vector6 k2 = plant.derivatives(t + h / 2, x + h / 2 * k1, 0.05);
    const Vector6 k3 = plant.derivatives(t + h / 2, x + h / 2 * k2, 0.05);
    const Vector6 k4 = plant.derivatives(t + h, x + h * k3, 0.05);
    x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  ASSERT_GT(std::abs(x[1] - c.x0[1]), 1e-3);  // alpha moves: its rate matters
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(x[i], sim_final[i], 1e-8 * std::max(1.0, std::abs(sim_final[i]))) << i;
}
