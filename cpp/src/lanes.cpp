// The lanes kernel's public class (lanes.hpp): its settings, the choice of the integrator's
// instance (lanes_rk4.cpp, lanes_dopri5.cpp, lanes_dop853.cpp) and a single run through it. The
// group, the surface and the driver are in lanes_kernel.hpp.
#include "lanes_kernel.hpp"

namespace hsuv {

namespace lanes_detail {

LaneRunResult run_scalar(const ScenarioConfig& c, double band, Interrupt* interrupt) {
  const SimulationResult r = run_for_metrics(c, band, interrupt);
  LaneRunResult out;
  out.metrics = r.metrics;
  out.message = r.message;
  out.scalar = true;
  return out;
}

}  // namespace lanes_detail

LanesKernel::LanesKernel(const ScenarioConfig& base, const std::vector<std::string>& names, double settle_band)
    : base_(base), settle_band_(settle_band) {
  const std::string why = lanes_unsupported_reason(base, names);
  if (!why.empty()) throw std::invalid_argument("engine 'lanes': the scenario is not vectorisable: " + why);
  const Uniform u = make_uniform(base, names, settle_band);
  perturb_structured_ = u.perturbation_structured;
  perturb_moment_ = u.perturbation_moment;
}

void LanesKernel::run(const std::function<long()>& next, const std::function<void(long, ScenarioConfig&)>& build,
                      const std::function<void(long, const LaneRunResult&)>& done,
                      const std::function<void(long, const std::exception&)>& failed,
                      Interrupt* interrupt) const {
  const lanes_detail::KernelSettings settings{base_, settle_band_, perturb_structured_, perturb_moment_};
  switch (base_.options.integrator) {
    case IntegratorKind::Dopri5:
      return lanes_detail::run_dopri5(settings, next, build, done, failed, interrupt);
    case IntegratorKind::Dop853:
      return lanes_detail::run_dop853(settings, next, build, done, failed, interrupt);
    default:
      return lanes_detail::run_rk4(settings, next, build, done, failed, interrupt);
  }
}

LaneRunResult LanesKernel::run_one(const ScenarioConfig& config) const {
  bool given = false;
  LaneRunResult out;
  std::string error;
  run([&]() -> long { if (given) return -1; given = true; return 0; },
      [&](long, ScenarioConfig& c) { c = config; c.validate(); },
      [&](long, const LaneRunResult& r) { out = r; },
      [&](long, const std::exception& e) { error = e.what(); });
  if (!error.empty()) throw std::invalid_argument(error);
  return out;
}

}  // namespace hsuv
