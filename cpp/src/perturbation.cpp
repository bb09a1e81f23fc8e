#include "hsuv/perturbation.hpp"

#include <cmath>

#include "hsuv/laws.hpp"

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

PerturbationCoefficientsT<double> perturbation_coefficients(const Perturbation& p) {
  PerturbationCoefficientsT<double> c{};
  c.delta_f3 = p.delta_f3;
  c.delta_g3 = p.delta_g3;
  for (int j = 0; j < 5; ++j) {
    c.delta_k3[j] = p.delta_k3[j];
    c.phi_weights[j] = p.phi_weights[j];
    c.phi_scale[j] = p.phi_scale[j];
  }
  c.phi_amplitude = p.phi_amplitude;
  c.phi_omega = p.phi_omega;
  c.moment_bias = p.moment_bias;
  c.moment_amplitude = p.moment_amplitude;
  c.moment_omega = 2.0 * kPi * p.moment_frequency;
  return c;
}

PlantInput Perturbation::apply(double t, const Kinematics& k, double rho_ratio, double delta_e) const {
  // The templated terms (perturbation.hpp) on coefficients formed per call: cheap next to a
  // Python callable, and the functions of time replace their constants here.
  const PerturbationCoefficientsT<double> c = perturbation_coefficients(*this);
  double d[5];
  laws::regressor(k, d);
  PlantInput out;
  out.delta_e = delta_e;
  out.pitch_accel = physics::perturbation_accel(c, structured(), density_scaled, delta_f3_fn ? delta_f3_fn(t) : delta_f3,
                                                delta_g3_fn ? delta_g3_fn(t) : delta_g3, t, d, rho_ratio, delta_e);
  out.moment = moment_fn ? moment_fn(t) : physics::perturbation_moment(c, t);
  return out;
}

}  // namespace hsuv
