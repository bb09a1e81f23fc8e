// The control laws written once (docs/controllers.md; docs/cpp.md, "One source"): feedback
// linearisation, the sliding-mode law and the adaptive backstepping law with its projection and
// saturation fade, templated on the scalar T and the per-run coefficient scalar P (scalar.hpp).
// The Controller classes of controllers.hpp are the double instance; the lanes kernel runs the
// same functions on Batch.
#pragma once

#include <limits>

#include "hsuv/plant.hpp"
#include "hsuv/scalar.hpp"

namespace hsuv {

/// Switching function of the sliding-mode terms.
enum class Switching {
  Sign,           ///< sign(s): the ideal law; discontinuous right-hand side (use RK4 or the boundary layer)
  BoundaryLayer,  ///< eq. (16): l(s) = s / (|s| + delta)
  Saturation,     ///< sat(s / delta)
};

enum class AdaptiveRegressor { Scalar, Vector };

/// The numbers a law reads that may differ from run to run (the lanes kernel packs them per
/// lane), formed once from the law's settings and the controller's vehicle (law_coefficients()).
template <class P>
struct LawCoefficientsT {
  P c, k, q_s, delta;  ///< sliding surface slope, reaching gain, switching gain, boundary layer
  P kp, kd;            ///< feedback linearisation
  P gamma, phi_max;    ///< adaptation gain, projection bound
  P limit;             ///< |delta_cmd| <= limit = 1000 delta_max (finite when g3 vanishes)
  P fade_top;          ///< 1.1 delta_max: adaptation fades out between delta_max and fade_top
  P fade_gain;         ///< 1 / (0.1 delta_max)
  /// Gain-scheduled LQR: the schedule's wetted fractions (decreasing), the reciprocals of its two
  /// spans, the closed-loop stiffness and damping designed at each point, and the map from the
  /// controller medium's density ratio r to its wetted fraction, sigma = (r - r_air) sigma_per_ratio.
  P lqr_sigma[3], lqr_inverse_span[2], lqr_stiffness[3], lqr_damping[3];
  P lqr_rho_air, lqr_sigma_per_ratio;

  template <class Self, class F>
  static void for_each_field(Self& s, F&& f) {
    f(s.c), f(s.k), f(s.q_s), f(s.delta), f(s.kp), f(s.kd), f(s.gamma), f(s.phi_max), f(s.limit), f(s.fade_top),
        f(s.fade_gain);
    for (auto& x : s.lqr_sigma) f(x);
    for (auto& x : s.lqr_inverse_span) f(x);
    for (auto& x : s.lqr_stiffness) f(x);
    for (auto& x : s.lqr_damping) f(x);
    f(s.lqr_rho_air), f(s.lqr_sigma_per_ratio);
  }
};

/// Settings of a law shared by every run of a batch (they select code, not numbers).
struct LawOptions {
  Switching switching = Switching::BoundaryLayer;
  bool backstep = true;
  bool density_scaled = true;
  bool saturation_fade = true;
  double inverse_scale[5] = {1, 1, 1, 1, 1};  ///< 1 / scale_j of the adaptive regressor
  double weights[5] = {1, 1, 1, 1, 1};        ///< w_j of the scalar regressor
  bool lyapunov = true;                       ///< form the logged V (the lanes kernel logs none)
  double phi_reference[5] = {0, 0, 0, 0, 0};  ///< true phi if known: only for the logged V
};

/// What every law is written in: the tracking errors, the reference's acceleration, the pitch
/// channel (f3h, g3h) and density ratio r(sigma_hat) of the controller's model, the regressor d(x).
template <class T>
struct LawTermsT {
  T e1, e2, z2r_dot;
  PitchChannelT<T> pc;
  T rho_ratio;
  T d[5];  ///< held by value: a pointer here would keep the regressor in memory
};

template <class T>
struct LawOutputT {
  T delta_cmd;
  T s = T(std::numeric_limits<double>::quiet_NaN());
  T lyapunov = T(std::numeric_limits<double>::quiet_NaN());
};

namespace laws {

template <class T, class P>
HSUV_INLINE T switching_value(Switching kind, const T& s, const P& delta) {
  switch (kind) {
    case Switching::Sign: return math::select(s > 0.0, T(1.0), math::select(s < 0.0, T(-1.0), T(0.0)));
    case Switching::BoundaryLayer: return s / (math::abs(s) + delta);
    case Switching::Saturation: return math::clamp(T(s / delta), T(-1.0), T(1.0));
  }
  return T(0.0);
}

/// delta = numerator / g3h, kept finite when g3h vanishes (|delta| <= limit).
template <class T, class P>
HSUV_INLINE T invert(const T& numerator, const T& g3, const P& limit) {
  const T quotient = numerator * (1.0 / g3);  // 1 / g3h is ready before the numerator
  const T lo = -limit, hi = limit;
  const T vanishing = math::select(numerator > 0.0, lo, hi);  // g3 < 0
  return math::select(math::mask_not(math::abs(g3) > 1e-300), vanishing, math::clamp(quotient, lo, hi));
}

/// Plain feedback linearisation: g3h u = z2r_dot - f3h - kd e2 - kp e1.
template <class T, class P>
HSUV_INLINE LawOutputT<T> feedback_linearization(const LawCoefficientsT<P>& g, const T& e1, const T& e2,
                                                 const T& z2r_dot, const PitchChannelT<T>& pc) {
  LawOutputT<T> out;
  out.delta_cmd = invert(T(z2r_dot - pc.f3 - g.kd * e2 - g.kp * e1), pc.g3, g.limit);
  out.lyapunov = 0.5 * (g.kp * e1 * e1 + e2 * e2);
  return out;
}

/// Model-following sliding-mode law: g3h u = z2r_dot - f3h - c e2 - k s - q_s l(s).
template <class T, class P>
HSUV_INLINE LawOutputT<T> sliding_mode(const LawCoefficientsT<P>& g, Switching switching, const T& e1, const T& e2,
                                       const T& z2r_dot, const PitchChannelT<T>& pc) {
  const T s = g.c * e1 + e2;
  LawOutputT<T> out;
  out.s = s;
  out.delta_cmd = invert(T(z2r_dot - pc.f3 - g.c * e2 - g.k * s - g.q_s * switching_value(switching, s, g.delta)),
                         pc.g3, g.limit);
  out.lyapunov = 0.5 * s * s;
  return out;
}

/// The value at `sigma` of a quantity given at the three schedule points sigma_0 > sigma_1 >
/// sigma_2: linear between neighbours, held beyond the ends.
template <class T, class P>
HSUV_INLINE T scheduled(const LawCoefficientsT<P>& g, const P* value, const T& sigma) {
  const T upper = math::clamp(T((sigma - g.lqr_sigma[1]) * g.lqr_inverse_span[0]), T(0.0), T(1.0));
  const T lower = math::clamp(T((sigma - g.lqr_sigma[2]) * g.lqr_inverse_span[1]), T(0.0), T(1.0));
  return math::select(sigma >= g.lqr_sigma[1], T(value[1] + upper * (value[0] - value[1])),
                      T(value[2] + lower * (value[1] - value[2])));
}

/// The controller medium's wetted fraction from its density ratio r = rho / rho_water, which
/// physical density makes linear in sigma: r = r_air + sigma (1 - r_air).
template <class T, class P>
HSUV_INLINE T scheduled_sigma(const LawCoefficientsT<P>& g, const T& rho_ratio) {
  return math::clamp(T((rho_ratio - g.lqr_rho_air) * g.lqr_sigma_per_ratio), T(0.0), T(1.0));
}

/// Gain-scheduled LQR on the pitch channel, in feedback-linearised form:
///   g3h u = z2r_dot - f3h - k_theta(sigma) e1 - k_omega(sigma) e2,
/// where k_theta = b2 K_1 - a21 and k_omega = b2 K_2 - a22 are the closed-loop stiffness and
/// damping that the LQR gain K of the pitch channel's linearisation (a21, a22, b2) gives at each
/// schedule point, interpolated on the controller medium's wetted fraction. Nominally the error
/// then obeys e2' = -k_theta e1 - k_omega e2: at a design point the poles of A - B K.
template <class T, class P>
HSUV_INLINE LawOutputT<T> gain_scheduled_lqr(const LawCoefficientsT<P>& g, const T& e1, const T& e2, const T& z2r_dot,
                                             const PitchChannelT<T>& pc, const T& rho_ratio) {
  const T sigma = scheduled_sigma(g, rho_ratio);
  const T stiffness = scheduled(g, g.lqr_stiffness, sigma);
  const T damping = scheduled(g, g.lqr_damping, sigma);
  LawOutputT<T> out;
  out.delta_cmd = invert(T(z2r_dot - pc.f3 - damping * e2 - stiffness * e1), pc.g3, g.limit);
  out.lyapunov = 0.5 * (stiffness * e1 * e1 + e2 * e2);
  return out;
}

/// Regressor d(x) = [v_x omega, -v^2 alpha, -v omega, sin(theta), cos(theta)] (eq. 10).
template <class T>
HSUV_INLINE void regressor(const KinematicsT<T>& k, T* d) {
  d[0] = k.vx * k.omega;
  d[1] = -k.v * k.v * k.alpha;
  d[2] = -k.v * k.omega;
  d[3] = k.sin_theta;
  d[4] = k.cos_theta;
}

/// dbar = r d / scale (N = 5) or r sum_j w_j d_j / scale_j (N = 1).
template <int N, class T>
HSUV_INLINE void scaled_regressor(const LawOptions& o, const T& r, const T* d, T* dbar) {
  if constexpr (N == 5) {
    for (int j = 0; j < 5; ++j) dbar[j] = r * d[j] * o.inverse_scale[j];
  } else {
    T sum = T(0.0);
    for (int j = 0; j < 5; ++j) sum += o.weights[j] * d[j] * o.inverse_scale[j];
    dbar[0] = r * sum;
  }
}

/// Adaptive backstepping SMC with N = 1 or 5 estimates xc (docs/controllers.md):
///   g3h u = z2r_dot - f3h - c e2 - e1 - phihat^T dbar - k s - q_s l(s),
///   phihat_dot = mu gamma dbar s, projected onto |phihat_j| <= phi_max.
/// `r` is rho(sigma_hat) / rho_water of the controller's medium; o.phi_reference (N entries)
/// only enters the logged Lyapunov function. xc_dot may be null (the command alone).
template <int N, class T, class P>
HSUV_INLINE LawOutputT<T> adaptive_backstepping(const LawCoefficientsT<P>& g, const LawOptions& o, const T& e1,
                                                const T& e2, const T& z2r_dot, const PitchChannelT<T>& pc,
                                                const T& r, const T* d, const T* xc, T* xc_dot) {
  const T s = g.c * e1 + e2;
  T dbar[N];
  scaled_regressor<N>(o, o.density_scaled ? r : T(1.0), d, dbar);
  T phi_term = T(0.0);
  for (int j = 0; j < N; ++j) phi_term += xc[j] * dbar[j];
  const T numerator = z2r_dot - pc.f3 - g.c * e2 - (o.backstep ? e1 : T(0.0)) - phi_term - g.k * s -
                      g.q_s * switching_value(o.switching, s, g.delta);
  LawOutputT<T> out;
  out.s = s;
  out.delta_cmd = invert(numerator, pc.g3, g.limit);
  if (o.lyapunov) {
    T tilde = T(0.0);
    for (int j = 0; j < N; ++j) tilde += (o.phi_reference[j] - xc[j]) * (o.phi_reference[j] - xc[j]);
    const T adaptation = math::select(g.gamma > 0.0, T(0.5 * tilde / g.gamma), T(0.0));
    out.lyapunov = 0.5 * ((o.backstep ? T(e1 * e1) : T(0.0)) + s * s) + adaptation;
  }
  if (xc_dot != nullptr) {
    // Lipschitz fade of adaptation while the actuator saturates (a hard freeze would make the
    // closed loop discontinuous): mu = clip((1.1 dmax - |u|) / (0.1 dmax), 0, 1).
    const T mu = o.saturation_fade ? math::clamp(T((g.fade_top - math::abs(out.delta_cmd)) * g.fade_gain), T(0.0), T(1.0))
                                   : T(1.0);
    const T mu_gamma = mu * g.gamma;
    auto on_bound = math::mask_not(math::abs(xc[0]) < g.phi_max);
    for (int j = 0; j < N; ++j) {
      xc_dot[j] = mu_gamma * dbar[j] * s;
      on_bound = on_bound | math::mask_not(math::abs(xc[j]) < g.phi_max);
    }
    if (math::any(on_bound)) {  // rare: an estimate on its bound
      for (int j = 0; j < N; ++j) {
        // Projection: rates pointing out of |phihat_j| <= phi_max are zeroed.
        const T rate = xc_dot[j];
        const auto outward = ((xc[j] >= g.phi_max) & (rate > 0.0)) | ((xc[j] <= -g.phi_max) & (rate < 0.0));
        xc_dot[j] = math::select(outward, T(0.0), rate);
      }
    }
  }
  return out;
}

}  // namespace laws
}  // namespace hsuv
