// Plant-only perturbations of the pitch channel (the paper's eq. (10); docs/scenarios.md). The
// controller never sees them: relative errors on coefficients are applied by giving the plant a
// perturbed VehicleParams and the controller the nominal one.
#pragma once

#include <functional>

#include "hsuv/model.hpp"

namespace hsuv {

/// omega_dot += r(sigma) [Delta f3(t) + Delta g3(t) delta_e + sum_j Delta k3j d_j(x) + phi(t) dbar(x)]
/// and M_z += M_d(t), with r = rho(sigma)/rho_water when density_scaled (every term is a
/// hydrodynamic error: it vanishes with the fluid in air), else 1. M_d is an external moment
/// [N m] and is never scaled. phi(t) = phi_amplitude sin(phi_omega t) acts along the paper's
/// scalar regressor direction dbar = sum_j w_j d_j / scale_j.
struct Perturbation {
  double delta_f3 = 0.0;  ///< [rad/s^2] (paper-fig3: 3.5)
  double delta_g3 = 0.0;  ///< [rad/s^2 per rad] (paper-fig3: 3.5)
  std::function<double(double)> delta_f3_fn;  ///< if set, Delta f3(t) replaces delta_f3
  std::function<double(double)> delta_g3_fn;  ///< if set, Delta g3(t) replaces delta_g3
  Vector5 delta_k3 = Vector5::Zero();         ///< errors of k31..k35 (units of k3j)
  double phi_amplitude = 0.0;  ///< [rad/s^2] (paper-phi2: 2)
  double phi_omega = 1.0;      ///< angular frequency of phi(t) [rad/s] (paper-phi2: 1, "2 sin t")
  Vector5 phi_scale = (Vector5() << 6.0, 45.0, 6.0, 1.0, 1.0).finished();
  Vector5 phi_weights = Vector5::Ones();
  bool density_scaled = true;
  double moment_bias = 0.0;       ///< constant part of M_d [N m]
  double moment_amplitude = 0.0;  ///< sinusoidal part of M_d [N m]
  double moment_frequency = 0.0;  ///< [Hz]
  std::function<double(double)> moment_fn;  ///< if set, M_d(t) replaces bias + sine

  bool active() const;
  void validate() const;
  /// The pitch acceleration and disturbance moment this perturbation adds at one instant.
  PlantInput apply(double t, const Kinematics& k, double rho_ratio, double delta_e) const;
};

}  // namespace hsuv
