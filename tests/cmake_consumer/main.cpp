// Links the installed hsuv::hsuv_core and runs the first 7 s of the paper's Fig. 2 scenario (the
// centre of buoyancy crosses the surface near t = 5 s). Exit code 0 when the run reached t_end,
// crossed the surface once inside the window, tracked its command and the verdict agrees.
#include <cmath>
#include <cstdio>

#include "hsuv/scenario.hpp"

int main() {
  using namespace hsuv;
  ScenarioConfig config = scenarios::paper_fig2();
  config.options.t_end = 7.0;
  const SimulationResult r = make_simulator(config).run(config.x0);
  const Metrics m = compute_metrics(r, config.plant_vehicle.delta_max);
  const Verdict v = judge(m, r.message, config);

  int crossings = 0;
  for (const SurfaceEvent& e : r.events) crossings += (e.name == "cb_crosses_surface");
  const double t_last = r.log(r.log.rows() - 1, 0);
  std::printf("hsuv consumer: t = %.3f s, CB crossing at %.3f s, max |e1| = %.4f deg, verdict %s (%s)\n", t_last,
              m.exit_time, m.max_e1 / kDegree, to_string(v.kind), v.reason.c_str());

  bool ok = true;
  auto check = [&ok](bool condition, const char* what) {
    if (!condition) std::printf("FAILED: %s\n", what);
    ok = ok && condition;
  };
  check(r.status == IntegrationStatus::Success && std::abs(t_last - 7.0) < 1e-9, "the run reaches t_end = 7 s");
  check(crossings == 1 && m.exit_time > 4.0 && m.exit_time < 6.0, "one CB crossing, between 4 s and 6 s");
  check(m.max_e1 < 1.0 * kDegree, "max |e1| below 1 deg");
  check(v.kind == VerdictKind::Tracked, "verdict tracked");
  return ok ? 0 : 1;
}
