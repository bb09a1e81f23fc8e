// 01: the plant alone through the water exit (mirrors examples/01_open_loop_exit.py).
//   cmake -S . -B build -DHSUV_BUILD_EXAMPLES=ON && cmake --build build && ./build/example_01_open_loop_exit
#include <cmath>
#include <cstdio>
#include <memory>

#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/simulator.hpp"

int main() {
  using namespace hsuv;
  const Model model(presets::torpedo_533(), presets::torpedo_533_environment());  // physical density
  SimulationOptions options;
  options.integrator = IntegratorKind::Dopri5;
  options.t_end = 3.0;
  options.rtol = options.atol = 1e-10;
  const Simulator sim(model, std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(1.0 * kDegree)),
                      ReferenceModel{}, Command{}, Perturbation{}, options);
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 3.0 * kDegree, -20.0, 0.0;  // v, alpha, omega, theta, x0, y0 (SI, rad)
  const SimulationResult r = sim.run(x0);
  for (const SurfaceEvent& ev : r.events)
    std::printf("%-22s t = %.6f s   v = %.2f m/s\n", ev.name.c_str(), ev.t, ev.state[0]);
  const PitchChannel pc = model.f3_g3(0.0, x0);
  std::printf("at t = 0: omega_dot = f3 + g3 delta_e with f3 = %.4g rad/s^2, g3 = %.4g rad/s^2/rad\n", pc.f3, pc.g3);
  const auto last = r.log.row(r.log.rows() - 1);
  std::printf("final: v = %.2f m/s, theta = %.2f deg, sigma = %g\n", last[column::v], last[column::theta] / kDegree,
              last[column::sigma]);
  return r.ok() ? 0 : 1;
}
