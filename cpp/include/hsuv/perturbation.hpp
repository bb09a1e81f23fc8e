// Plant-only perturbations of the pitch channel (the paper's eq. (10); docs/scenarios.md). The
// controller never sees them: relative errors on coefficients are applied by giving the plant a
// perturbed VehicleParams and the controller the nominal one.
#pragma once

#include <functional>

#include "hsuv/laws.hpp"
#include "hsuv/model.hpp"

namespace hsuv {

template <class P>
struct PerturbationCoefficientsT;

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
  /// Whether the state-dependent terms (Delta k3 . d, phi(t) dbar) are present.
  bool structured() const { return !delta_k3.isZero(0.0) || phi_amplitude != 0.0; }
  /// The pitch acceleration and disturbance moment this perturbation adds at one instant.
  PlantInput apply(double t, const Kinematics& k, double rho_ratio, double delta_e) const;
  /// The plant's input at one instant on any scalar, the one composition of the simulator, the
  /// lanes kernel's surface path and the Jacobians: the elevator, the pitch acceleration with the
  /// functions of time in place of their constants (`c` = perturbation_coefficients(*this),
  /// formed once by the caller; `structured_terms` as structured(), or forced on) and M_d.
  template <class T>
  PlantInputT<T> input(const PerturbationCoefficientsT<double>& c, bool structured_terms, double t,
                       const KinematicsT<T>& k, const T& rho_ratio, const T& delta_e) const;
};

/// A perturbation's numbers (without the functions of time), per run in a batch.
template <class P>
struct PerturbationCoefficientsT {
  P delta_f3, delta_g3, delta_k3[5];
  P phi_amplitude, phi_omega, phi_weights[5], phi_scale[5];
  P moment_bias, moment_amplitude, moment_omega;  ///< moment_omega = 2 pi moment_frequency [rad/s]

  template <class Self, class F>
  static void for_each_field(Self& s, F&& f) {
    f(s.delta_f3), f(s.delta_g3);
    for (auto& x : s.delta_k3) f(x);
    f(s.phi_amplitude), f(s.phi_omega);
    for (auto& x : s.phi_weights) f(x);
    for (auto& x : s.phi_scale) f(x);
    f(s.moment_bias), f(s.moment_amplitude), f(s.moment_omega);
  }
};
PerturbationCoefficientsT<double> perturbation_coefficients(const Perturbation& p);

namespace physics {
/// The perturbation's pitch acceleration r(sigma) [Delta f3 + Delta g3 delta_e + Delta k3 . d +
/// phi(t) dbar] (the state terms only when `structured`), with Delta f3 and Delta g3 given.
template <class T, class P>
HSUV_INLINE T perturbation_accel(const PerturbationCoefficientsT<P>& c, bool structured, bool density_scaled,
                                 const T& delta_f3, const T& delta_g3, const T& t, const T* d, const T& rho_ratio,
                                 const T& delta_e) {
  // Every term is a hydrodynamic error: it scales with the fluid's density and vanishes in air.
  T accel = delta_f3 + delta_g3 * delta_e;
  if (structured) {
    T model_error = c.delta_k3[0] * d[0];
    for (int j = 1; j < 5; ++j) model_error += c.delta_k3[j] * d[j];
    accel += model_error;
    T dbar = T(0.0);
    for (int j = 0; j < 5; ++j) dbar += c.phi_weights[j] * d[j] / c.phi_scale[j];
    accel = math::select(c.phi_amplitude != 0.0, T(accel + c.phi_amplitude * math::sin(T(c.phi_omega * t)) * dbar),
                         accel);
  }
  return density_scaled ? T(rho_ratio * accel) : accel;
}
/// M_d(t) = bias + amplitude sin(2 pi f t) [N m] (never scaled).
template <class T, class P>
HSUV_INLINE T perturbation_moment(const PerturbationCoefficientsT<P>& c, const T& t) {
  return c.moment_bias + c.moment_amplitude * math::sin(T(c.moment_omega * t));
}
}  // namespace physics

template <class T>
PlantInputT<T> Perturbation::input(const PerturbationCoefficientsT<double>& c, bool structured_terms, double t,
                                   const KinematicsT<T>& k, const T& rho_ratio, const T& delta_e) const {
  T d[5];
  laws::regressor(k, d);
  PlantInputT<T> out;
  out.delta_e = delta_e;
  out.pitch_accel = physics::perturbation_accel(c, structured_terms, density_scaled,
                                                T(delta_f3_fn ? delta_f3_fn(t) : delta_f3),
                                                T(delta_g3_fn ? delta_g3_fn(t) : delta_g3), T(t), d, rho_ratio, delta_e);
  // Without a sine the moment is its bias (bias + 0 sin = bias exactly for a bias != 0; a zero
  // moment adds nothing either way): no sin per evaluation.
  out.moment = T(moment_fn                      ? moment_fn(t)
                 : c.moment_amplitude == 0.0 ? c.moment_bias
                                              : physics::perturbation_moment(c, t));
  return out;
}

}  // namespace hsuv
