// 02: the paper's Fig. 2 scenario and its metrics (mirrors examples/02_paper_fig2.py).
// scenarios::paper_fig2() is the same run as python/hsuv/scenarios/paper-fig2.toml.
#include <cstdio>

#include "hsuv/scenario.hpp"

int main() {
  using namespace hsuv;
  ScenarioConfig config = scenarios::paper_fig2();
  const SimulationResult r = make_simulator(config).run(config.x0);
  const Metrics m = compute_metrics(r, config.plant_vehicle.delta_max);
  const Verdict v = judge(m, r.message, config);  // tracked, lost_tracking, saturated, tumbled, ...
  std::printf("verdict: %s (%s)\n", to_string(v.kind), v.reason.c_str());
  std::printf("max |e1| = %.4f deg, CB crossing at t = %.3f s, v = %.2f m/s, max |delta_e| = %.2f deg\n",
              m.max_e1 / kDegree, m.exit_time, m.exit_speed, m.max_delta / kDegree);

  config.model.density = DensityMode::Physical;  // the honest physics, with a controller that
  config.controller.model = ControllerModel::Scheduled;  // knows the medium it is in
  const Metrics mp = compute_metrics(make_simulator(config).run(config.x0), config.plant_vehicle.delta_max);
  std::printf("physical density: max |e1| = %.4f deg, max |delta_e| = %.1f deg\n", mp.max_e1 / kDegree,
              mp.max_delta / kDegree);
  return v.ok() ? 0 : 1;
}
