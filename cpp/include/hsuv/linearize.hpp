// Exact linearisation of the closed loop (docs/model.md, Linearisation): the Jacobians of the
// simulator's right-hand side by forward-mode automatic differentiation of the same templated
// plant, law, reference model and perturbation the simulation runs (scalar.hpp: AutoDiff).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "hsuv/simulator.hpp"

namespace hsuv {

/// x_dot = A dx + B d(theta_c) about a point of the closed loop.
struct ClosedLoopLinearization {
  Eigen::MatrixXd A;               ///< d state_dot / d state (n x n)
  Eigen::VectorXd B;               ///< d state_dot / d theta_c (n): the command is the input
  Eigen::VectorXd state_dot;       ///< the right-hand side itself
  std::vector<std::string> states; ///< v, alpha, omega, theta, x0, y0, z1r, z2r, then the controller's
  double delta_e = 0.0;            ///< the elevator at the point (the saturated command) [rad]
  bool saturated = false;          ///< |delta_cmd| >= delta_max: the elevator does not respond (B's path is cut)
};

/// The closed loop of `sim` at time t and `state` = [v, alpha, omega, theta, x0, y0, z1r, z2r,
/// controller states...] (public plant state, radians), with the command theta_c(t) as input and
/// the elevator following the law continuously, saturated at delta_max (the actuator's lag and
/// rate limit, which the linearisation leaves out, must be off: refused otherwise). The regime
/// is the state's own. Laws: feedback_linearization, smc, adaptive_backstepping.
ClosedLoopLinearization linearize_closed_loop(const Simulator& sim, double t, const Eigen::VectorXd& state);

}  // namespace hsuv
