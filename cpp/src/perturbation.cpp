#include "hsuv/perturbation.hpp"

#include <cmath>

#include "hsuv/fields.hpp"

#include "hsuv/laws.hpp"

namespace hsuv {

bool Perturbation::active() const {
  return delta_f3 != 0.0 || delta_g3 != 0.0 || delta_f3_fn || delta_g3_fn || !delta_k3.isZero(0.0) ||
         phi_amplitude != 0.0 || moment_bias != 0.0 || moment_amplitude != 0.0 || moment_fn;
}

void Perturbation::validate() const { check_fields(*this); }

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
  // Coefficients formed per call: cheap next to a Python callable.
  return input(perturbation_coefficients(*this), structured(), t, k, rho_ratio, delta_e);
}

}  // namespace hsuv
