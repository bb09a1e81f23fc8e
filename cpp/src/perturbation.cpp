#include "hsuv/perturbation.hpp"

#include <cmath>

namespace hsuv {

bool Perturbation::active() const {
  return delta_f3 != 0.0 || delta_g3 != 0.0 || delta_f3_fn || delta_g3_fn || !delta_k3.isZero(0.0) ||
         phi_amplitude != 0.0 || moment_bias != 0.0 || moment_amplitude != 0.0 || moment_fn;
}

void Perturbation::validate() const {
  detail::require_finite("Perturbation.delta_f3", delta_f3);
  detail::require_finite("Perturbation.delta_g3", delta_g3);
  detail::require_finite("Perturbation.phi_amplitude", phi_amplitude);
  detail::require_finite("Perturbation.phi_omega", phi_omega);
  detail::require_finite("Perturbation.moment_bias", moment_bias);
  detail::require_finite("Perturbation.moment_amplitude", moment_amplitude);
  detail::require_non_negative("Perturbation.moment_frequency", moment_frequency);
  for (int j = 0; j < 5; ++j) {
    detail::require_finite("Perturbation.delta_k3[" + std::to_string(j) + "]", delta_k3[j]);
    detail::require_positive("Perturbation.phi_scale[" + std::to_string(j) + "]", phi_scale[j]);
    detail::require_finite("Perturbation.phi_weights[" + std::to_string(j) + "]", phi_weights[j]);
  }
}

PlantInput Perturbation::apply(double t, const Kinematics& k, double rho_ratio, double delta_e) const {
  PlantInput out;
  out.delta_e = delta_e;
  const double df3 = delta_f3_fn ? delta_f3_fn(t) : delta_f3;
  const double dg3 = delta_g3_fn ? delta_g3_fn(t) : delta_g3;
  // Every term is a hydrodynamic error: it scales with the fluid's density and vanishes in air.
  double accel = df3 + dg3 * delta_e;
  if (!delta_k3.isZero(0.0) || phi_amplitude != 0.0) {
    const Vector5 d = Model::regressor(k);
    accel += delta_k3.dot(d);
    if (phi_amplitude != 0.0) {
      double dbar = 0.0;
      for (int j = 0; j < 5; ++j) dbar += phi_weights[j] * d[j] / phi_scale[j];
      accel += phi_amplitude * std::sin(phi_omega * t) * dbar;
    }
  }
  if (density_scaled) accel *= rho_ratio;
  out.pitch_accel = accel;
  out.moment = moment_fn ? moment_fn(t)
                         : moment_bias + moment_amplitude * std::sin(2.0 * kPi * moment_frequency * t);
  return out;
}

}  // namespace hsuv
