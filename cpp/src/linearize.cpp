#include "hsuv/linearize.hpp"

#include <cmath>
#include <stdexcept>

#include "hsuv/controllers.hpp"
#include "hsuv/laws.hpp"
#include "hsuv/perturbation.hpp"
#include "hsuv/reference.hpp"

static_assert(hsuv::kMaxStateDim + 1 <= hsuv::kAutoDiffVariables, "a closed-loop state and the command");

namespace hsuv {

namespace {

template <class Law>
ClosedLoopLinearization linearize_with(const Simulator& sim, const Law& law, double t, const Eigen::VectorXd& state) {
  const Model& plant = sim.plant();
  const int nc = law.num_states();
  const int n = 8 + nc;

  auto variable = [&](double value, int index) { return AutoDiff(value, kAutoDiffVariables, index); };
  auto constant = [&](double value) { return AutoDiff(value); };

  AutoDiff x[6], xb[6];
  for (int i = 0; i < 6; ++i) x[i] = variable(state[i], i);
  physics::body_of_public(x, xb);
  const AutoDiff z1r = variable(state[6], 6), z2r = variable(state[7], 7);
  AutoDiff xc[kMaxStateDim], xc_dot[kMaxStateDim];
  for (int j = 0; j < nc; ++j) xc[j] = variable(state[8 + j], 8 + j);
  const AutoDiff theta_c = variable(sim.command().value(t), n);
  const AutoDiff tt = constant(t);

  const Regime regime = plant.regime_of(state[4], state[3]);
  const KinematicsT<AutoDiff> k = KinematicsT<AutoDiff>::of_body(xb);
  const AutoDiff z2r_dot = physics::reference_accel(sim.reference(), z1r, z2r, theta_c);
  LawInputT<AutoDiff> in{tt, k, regime, AutoDiff(k.theta - z1r), AutoDiff(k.omega - z2r), z2r_dot};
  const LawOutputT<AutoDiff> out = law.law(in, xc, nc > 0 ? xc_dot : nullptr);
  const double dmax = plant.vehicle().delta_max;
  const AutoDiff delta = math::clamp(out.delta_cmd, constant(-dmax), constant(dmax));

  PlantInputT<AutoDiff> input;
  input.delta_e = delta;
  input.pitch_accel = constant(0.0);
  input.moment = constant(0.0);
  const Perturbation& p = sim.perturbation();
  if (p.active()) {
    const AutoDiff r = plant.medium(plant.immersion(k, regime)).rho / plant.environment().rho_water;
    input = p.input(perturbation_coefficients(p), p.structured(), t, k, r, delta);
  }
  AutoDiff dxb[6];
  plant.body_derivatives(tt, k, input, regime, dxb);

  AutoDiff rates[kMaxStateDim];
  physics::public_rates(xb, dxb, rates);
  rates[6] = z2r;
  rates[7] = z2r_dot;
  for (int j = 0; j < nc; ++j) rates[8 + j] = xc_dot[j];

  ClosedLoopLinearization lin;
  lin.A.resize(n, n);
  lin.B.resize(n);
  lin.state_dot.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto& g = rates[i].derivatives();
    lin.state_dot[i] = rates[i].value();
    lin.A.row(i) = g.head(n).transpose();
    lin.B[i] = g[n];
  }
  lin.states = {"v", "alpha", "omega", "theta", "x0", "y0", "z1r", "z2r"};
  for (const auto& name : law.state_names()) lin.states.push_back(name);
  lin.delta_e = delta.value();
  lin.saturated = !(std::abs(out.delta_cmd.value()) < dmax);
  return lin;
}

}  // namespace

ClosedLoopLinearization linearize_closed_loop(const Simulator& sim, double t, const Eigen::VectorXd& state) {
  const Controller& c = sim.controller();
  const int n = 8 + c.num_states();
  if (state.size() != n)
    throw std::invalid_argument("linearize_closed_loop: state must have " + std::to_string(n) +
                                " entries (v, alpha, omega, theta, x0, y0, z1r, z2r, then " +
                                std::to_string(c.num_states()) + " controller states), got " +
                                std::to_string(state.size()));
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(state[i])) detail::throw_invalid("state[" + std::to_string(i) + "]", "finite", state[i]);
  if (!(state[0] > 0.0)) detail::throw_invalid("state[0] (v)", "> 0: alpha is undefined at rest", state[0]);
  detail::require_finite("t", t);
  if (sim.plant().vehicle().actuator_tau > 0.0 || std::isfinite(sim.plant().vehicle().delta_rate_max))
    throw std::invalid_argument(
        "linearize_closed_loop: the actuator's lag (actuator_tau) and rate limit (delta_rate_max) are not part of "
        "the linearisation: set actuator_tau = 0 and delta_rate_max = inf");
  ClosedLoopLinearization out;
  bool templated = false;
  visit_law(c, [&](const auto& law) {
    using Law = std::decay_t<decltype(law)>;
    if constexpr (kTemplatedLaw<Law>) {
      out = linearize_with(sim, law, t, state);
      templated = true;
    }
  });
  if (!templated)
    throw std::invalid_argument("linearize_closed_loop: the controller '" + c.name() +
                                "' has no law written on any scalar (the model-based laws are)");
  return out;
}

}  // namespace hsuv
