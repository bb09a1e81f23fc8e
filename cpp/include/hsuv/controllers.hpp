// The paper's control laws and the baselines (the paper's sections 3-4; docs/controllers.md).
//
// Errors and sliding variable: e1 = theta - z1r, e2 = omega - z2r, s = c e1 + e2 (C = [c, 1]).
// Every law that inverts the model computes f3h, g3h from its own nominal Model (the plant may be
// perturbed; the controller never sees it) at the immersion its ControllerModel selects.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>

#include "hsuv/controller.hpp"

namespace hsuv {

/// Which model the controller inverts after the water exit.
enum class ControllerModel {
  Auto,       ///< the one that fits the plant: Water in paper density, Scheduled in physical density
  Water,      ///< the paper: "the controller remains the one designed for the former model" (sigma = 1)
  Scheduled,  ///< uses the measured immersion sigma(x0, theta) (or the known medium in switch mode)
  Air,        ///< sigma = 0 throughout
};

/// The one rule behind ControllerModel::Auto: in paper density the fluid's density does not
/// change at the exit, so the water model fits; in physical density the fin authority falls with
/// the wetted fraction and only the scheduled model follows it. Other choices are returned as given.
ControllerModel resolve_controller_model(ControllerModel which, DensityMode density);

/// Switching function of the sliding-mode terms.
enum class Switching {
  Sign,           ///< sign(s): the ideal law; discontinuous right-hand side (use RK4 or the boundary layer)
  BoundaryLayer,  ///< eq. (16): l(s) = s / (|s| + delta)
  Saturation,     ///< sat(s / delta)
};

double switching_value(Switching kind, double s, double delta);

/// Gains of the sliding-mode laws; the defaults are the paper's.
struct SlidingModeGains {
  double c = 5.0;       ///< sliding-surface slope [1/s]
  double k = 8.0;       ///< proportional reaching gain [1/s]
  double q_s = 0.01;    ///< switching gain [rad/s^2] (the paper's "rho", renamed: it clashes with density)
  double delta = 0.05;  ///< boundary-layer width (eq. 16) [rad/s]
  Switching switching = Switching::BoundaryLayer;
  void validate() const;
};

/// Base of the laws that invert the nominal model: holds the model and the immersion choice.
class ModelBasedController : public Controller {
 public:
  ModelBasedController(Model model, ControllerModel which);
  const Model& model() const { return model_; }
  ControllerModel controller_model() const { return which_; }  ///< never Auto (resolved at construction)
  /// The controller's (f3h, g3h) at a measured state.
  PitchChannel pitch_channel(const ControlInput& in) const;
  /// The immersion the controller's model uses at a measured state.
  Immersion immersion(const ControlInput& in) const;
  /// The regime the controller's model is in: submerged (water), air, or the plant's known
  /// regime (scheduled), so its shed-mass rate acts exactly where the plant's does.
  Phase regime(const ControlInput& in) const;
  /// delta = numerator / g3h, kept finite when g3h vanishes (|delta| <= 1000 delta_max).
  double invert(double numerator, double g3h) const;

 protected:
  Model model_;
  ControllerModel which_;
};

struct FeedbackLinearizationGains {
  double kp = 40.0;  ///< [1/s^2]
  double kd = 13.0;  ///< [1/s]
  void validate() const;
};

/// Baseline: plain feedback linearisation, g3h u = z2r_dot - f3h - kd e2 - kp e1.
/// Defaults kp = c k = 40, kd = c + k = 13 make its linear error dynamics those of the SMC.
class FeedbackLinearization final : public ModelBasedController {
 public:
  using Gains = FeedbackLinearizationGains;
  FeedbackLinearization(Model model, Gains gains = {}, ControllerModel which = ControllerModel::Auto);
  std::string name() const override { return "feedback_linearization"; }
  Diagnostics diagnostics() const override { return {false, true}; }
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  const Gains& gains() const { return gains_; }

 private:
  Gains gains_;
};

/// Model-following nonlinear SMC, eq. (9) corrected: s_dot = -q_s l(s) - k s, i.e.
///   g3h u = z2r_dot - f3h - c e2 - k s - q_s l(s).
class SlidingModeController final : public ModelBasedController {
 public:
  SlidingModeController(Model model, SlidingModeGains gains = {}, ControllerModel which = ControllerModel::Auto);
  std::string name() const override { return "smc"; }
  Diagnostics diagnostics() const override { return {true, true}; }
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  const SlidingModeGains& gains() const { return gains_; }

 private:
  SlidingModeGains gains_;
};

enum class AdaptiveRegressor { Scalar, Vector };

/// Settings of AdaptiveBacksteppingSMC; the defaults are the paper's gains.
struct AdaptiveSettings {
  SlidingModeGains gains{};
  double gamma = 20.0;              ///< adaptation gain Gamma = gamma I
  AdaptiveRegressor regressor = AdaptiveRegressor::Vector;
  Vector5 scale = (Vector5() << 6.0, 45.0, 6.0, 1.0, 1.0).finished();  ///< makes dbar O(1)
  Vector5 weights = Vector5::Ones();  ///< scalar regressor weights w_j
  double phi_max = 50.0;            ///< projection bound on |phihat_j|
  bool backstep = true;             ///< keep the -e1 backstepping term
  bool density_scaled = true;       ///< multiply the regressor by r(sigma_hat)
  bool saturation_fade = true;      ///< fade adaptation between |u_raw| = delta_max and 1.1 delta_max
  Vector5 phi_reference = Vector5::Zero();  ///< true phi if known: only for the logged V
  void validate() const;
};

/// Adaptive backstepping SMC, eqs. (12)-(13) corrected (docs/controllers.md, docs/errata.md):
///   g3h u = z2r_dot - f3h - c e2 - e1 - phihat^T dbar(x) - k s - q_s l(s),
///   phihat_dot = gamma dbar(x) s  (faded under saturation, projected onto |phihat_j| <= phi_max),
/// with V = e1^2/2 + s^2/2 + |phi - phihat|^2/(2 gamma) non-increasing for constant phi.
/// Regressor dbar = r(sigma_hat) d(x)/scale (5 parameters) or r(sigma_hat) sum_j w_j d_j/scale_j
/// (one parameter, as in the paper); r = rho(sigma_hat)/rho_water so a hydrodynamic uncertainty
/// learnt in water is not applied in air.
class AdaptiveBacksteppingSMC final : public ModelBasedController {
 public:
  using Regressor = AdaptiveRegressor;
  using Settings = AdaptiveSettings;
  AdaptiveBacksteppingSMC(Model model, Settings settings = {}, ControllerModel which = ControllerModel::Auto);
  std::string name() const override { return "adaptive_backstepping_smc"; }
  Diagnostics diagnostics() const override { return {true, true}; }
  int num_states() const override { return settings_.regressor == Regressor::Vector ? 5 : 1; }
  std::vector<std::string> state_names() const override;
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  /// dbar(x) at the controller's immersion; writes num_states() entries.
  void regressor(const ControlInput& in, const Immersion& im, double* dbar) const;
  const Settings& settings() const { return settings_; }

 private:
  Settings settings_;
  // Reciprocals formed once: the law multiplies (a division's latency sits on its critical path).
  double inverse_scale_[5];  ///< 1 / scale_j
  double fade_gain_;         ///< 1 / (0.1 delta_max)
};

struct PidGains {
  double kp = 2.0;    ///< [rad/rad]
  double ki = 1.0;    ///< [1/s]
  double kd = 0.5;    ///< [s]
  double k_aw = 10.0; ///< anti-windup back-calculation rate [1/s]
  double delta_max = 30.0 * kDegree;  ///< limit the anti-windup assumes [rad]
  void validate() const;
};

/// Baseline PID on the pitch error e1 = theta - z1r with back-calculation anti-windup:
///   u = kp e1 + ki I + kd e2,   I_dot = e1 + k_aw (sat(u) - u) / ki.
/// Positive error (nose too high) commands positive elevator (nose down, g3 < 0).
class PidController final : public Controller {
 public:
  using Gains = PidGains;
  explicit PidController(Gains gains = {});
  std::string name() const override { return "pid"; }
  int num_states() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"pid_integral"}; }
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  const Gains& gains() const { return gains_; }

 private:
  Gains gains_;
};

// ------------------------------------------------------------------------------------------------
// The laws' hot path, inline: the simulator calls the final classes' evaluate() by its qualified
// name (no virtual dispatch) and the compiler fuses law and plant into one right-hand side.

inline double switching_value(Switching kind, double s, double delta) {
  switch (kind) {
    case Switching::Sign: return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
    case Switching::BoundaryLayer: return s / (std::abs(s) + delta);
    case Switching::Saturation: return std::clamp(s / delta, -1.0, 1.0);
  }
  return 0.0;
}


inline Immersion ModelBasedController::immersion(const ControlInput& in) const {
  switch (which_) {
    case ControllerModel::Auto:  // resolved at construction: never reached
    case ControllerModel::Water: return Immersion{1.0, 0.0};
    case ControllerModel::Air: return Immersion{0.0, 0.0};
    case ControllerModel::Scheduled: return model_.immersion(in.kin, in.phase);
  }
  return Immersion{};
}

inline Phase ModelBasedController::regime(const ControlInput& in) const {
  switch (which_) {
    case ControllerModel::Auto:
    case ControllerModel::Water: return Phase::Submerged;
    case ControllerModel::Air: return Phase::Air;
    case ControllerModel::Scheduled: return in.phase;
  }
  return Phase::Submerged;
}

inline PitchChannel ModelBasedController::pitch_channel(const ControlInput& in) const {
  return model_.pitch_channel(in.t, in.kin, immersion(in), regime(in));
}

inline double ModelBasedController::invert(double numerator, double g3h) const {
  const double limit = 1000.0 * model_.vehicle().delta_max;
  if (!(std::abs(g3h) > 1e-300)) return numerator > 0 ? -limit : limit;  // g3 < 0
  return std::clamp(numerator * (1.0 / g3h), -limit, limit);  // 1 / g3h is ready before the numerator
}

namespace detail {
struct TrackingErrors {
  double e1, e2;
};
inline TrackingErrors errors_of(const ControlInput& in) { return {in.x[3] - in.z1r, in.x[2] - in.z2r}; }
}  // namespace detail


inline ControlOutput FeedbackLinearization::evaluate(const ControlInput& in, const double*, double*) const {
  const auto [e1, e2] = detail::errors_of(in);
  const PitchChannel pc = pitch_channel(in);
  ControlOutput out;
  out.delta_cmd = invert(in.z2r_dot - pc.f3 - gains_.kd * e2 - gains_.kp * e1, pc.g3);
  out.lyapunov = 0.5 * (gains_.kp * e1 * e1 + e2 * e2);
  return out;
}


inline ControlOutput SlidingModeController::evaluate(const ControlInput& in, const double*, double*) const {
  const auto [e1, e2] = detail::errors_of(in);
  const SlidingModeGains& g = gains_;
  const double s = g.c * e1 + e2;
  const PitchChannel pc = pitch_channel(in);
  ControlOutput out;
  out.s = s;
  out.delta_cmd = invert(in.z2r_dot - pc.f3 - g.c * e2 - g.k * s - g.q_s * switching_value(g.switching, s, g.delta), pc.g3);
  out.lyapunov = 0.5 * s * s;
  return out;
}


inline void AdaptiveBacksteppingSMC::regressor(const ControlInput& in, const Immersion& im, double* dbar) const {
  const Settings& st = settings_;
  const Kinematics& k = in.kin;
  const double d[5] = {k.vx * k.omega, -k.v * k.v * k.alpha, -k.v * k.omega, k.sin_theta, k.cos_theta};  // Model::regressor
  double r = 1.0;
  if (st.density_scaled) r = model_.medium(im).rho / model_.environment().rho_water;
  if (st.regressor == Regressor::Vector) {
    for (int j = 0; j < 5; ++j) dbar[j] = r * d[j] * inverse_scale_[j];
  } else {
    double sum = 0.0;
    for (int j = 0; j < 5; ++j) sum += st.weights[j] * d[j] * inverse_scale_[j];
    dbar[0] = r * sum;
  }
}

namespace detail {
/// The adaptive law's sums and rates over its N = 1 or 5 estimates (a compile-time N: unrolled,
/// and the projection is branch-free).
template <int N>
inline double adaptive_phi_term(const double* xc, const double* dbar) {
  double phi_term = 0.0;
  for (int j = 0; j < N; ++j) phi_term += xc[j] * dbar[j];
  return phi_term;
}
template <int N>
inline double adaptive_tilde(const double* phi_reference, const double* xc) {
  double tilde = 0.0;
  for (int j = 0; j < N; ++j) tilde += (phi_reference[j] - xc[j]) * (phi_reference[j] - xc[j]);
  return tilde;
}
template <int N>
inline void adaptive_rates(double mu_gamma, double s, double phi_max, const double* xc, const double* dbar,
                           double* xc_dot) {
  bool on_bound = false;
  for (int j = 0; j < N; ++j) {
    xc_dot[j] = mu_gamma * dbar[j] * s;
    on_bound |= !(std::abs(xc[j]) < phi_max);
  }
  if (!on_bound) return;  // the usual case: every estimate inside the projection bound
  for (int j = 0; j < N; ++j) {
    // Projection: rates pointing out of |phihat_j| <= phi_max are zeroed.
    const double rate = xc_dot[j];
    if ((xc[j] >= phi_max && rate > 0.0) || (xc[j] <= -phi_max && rate < 0.0)) xc_dot[j] = 0.0;
  }
}
}  // namespace detail

inline ControlOutput AdaptiveBacksteppingSMC::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  const Settings& st = settings_;
  const SlidingModeGains& g = st.gains;
  const auto [e1, e2] = detail::errors_of(in);
  const double s = g.c * e1 + e2;
  const Immersion im = immersion(in);
  const PitchChannel pc = model_.pitch_channel(in.t, in.kin, im, regime(in));
  const bool vector = st.regressor == Regressor::Vector;
  double dbar[5];
  regressor(in, im, dbar);
  const double phi_term = vector ? detail::adaptive_phi_term<5>(xc, dbar) : detail::adaptive_phi_term<1>(xc, dbar);

  const double numerator = in.z2r_dot - pc.f3 - g.c * e2 - (st.backstep ? e1 : 0.0) - phi_term - g.k * s -
                           g.q_s * switching_value(g.switching, s, g.delta);
  ControlOutput out;
  out.s = s;
  out.delta_cmd = invert(numerator, pc.g3);
  const double* phi_ref = st.phi_reference.data();
  const double tilde = vector ? detail::adaptive_tilde<5>(phi_ref, xc) : detail::adaptive_tilde<1>(phi_ref, xc);
  out.lyapunov = 0.5 * ((st.backstep ? e1 * e1 : 0.0) + s * s) + (st.gamma > 0 ? 0.5 * tilde / st.gamma : 0.0);

  if (xc_dot != nullptr) {
    // Lipschitz fade of adaptation while the actuator saturates (a hard freeze would make the
    // closed loop discontinuous): mu = clip((1.1 dmax - |u|) / (0.1 dmax), 0, 1).
    double mu = 1.0;
    if (st.saturation_fade) {
      const double dmax = model_.vehicle().delta_max;
      mu = std::clamp((1.1 * dmax - std::abs(out.delta_cmd)) * fade_gain_, 0.0, 1.0);
    }
    const double mu_gamma = mu * st.gamma;
    if (vector) {
      detail::adaptive_rates<5>(mu_gamma, s, st.phi_max, xc, dbar, xc_dot);
    } else {
      detail::adaptive_rates<1>(mu_gamma, s, st.phi_max, xc, dbar, xc_dot);
    }
  }
  return out;
}


}  // namespace hsuv
