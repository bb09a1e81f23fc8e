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
#include "hsuv/laws.hpp"

namespace hsuv {

/// What a law reads at one instant, on any scalar (ControlInput is its double form).
template <class T>
struct LawInputT {
  T t;
  KinematicsT<T> kin;
  Phase phase;          ///< the plant's regime (the known medium)
  T e1, e2;             ///< theta - z1r, omega - z2r
  T z2r_dot;
};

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
  Immersion immersion(const ControlInput& in) const { return immersion(in.kin, in.phase); }
  template <class T>
  ImmersionT<T> immersion(const KinematicsT<T>& k, Phase plant_regime) const;
  /// The regime the controller's model is in: submerged (water), air, or the plant's known
  /// regime (scheduled), so its shed-mass rate acts exactly where the plant's does.
  Phase regime(const ControlInput& in) const { return regime(in.phase); }
  Phase regime(Phase plant_regime) const;
  /// (f3h, g3h) and r(sigma_hat) = rho / rho_water of the controller's model, on any scalar.
  template <class T>
  PitchChannelT<T> pitch_channel(const LawInputT<T>& in, T* rho_ratio) const;
  /// The controller's medium's density over rho_water at a measured state (the adaptive
  /// regressor's r(sigma_hat)).
  double rho_ratio(const ControlInput& in) const;
  /// delta = numerator / g3h, kept finite when g3h vanishes (|delta| <= 1000 delta_max).
  double invert(double numerator, double g3h) const;
  /// The numbers and options of the law (laws.hpp), formed once: what the lanes kernel packs.
  const LawCoefficientsT<double>& coefficients() const { return coefficients_; }
  const LawOptions& law_options() const { return law_options_; }

 protected:
  Model model_;
  ControllerModel which_;
  LawCoefficientsT<double> coefficients_{};
  LawOptions law_options_{};
  void set_sliding_mode_gains(const SlidingModeGains& g);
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
  /// The law on any scalar (evaluate() is its double instance).
  template <class T>
  LawOutputT<T> law(const LawInputT<T>& in, const T* xc, T* xc_dot) const;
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
  template <class T>
  LawOutputT<T> law(const LawInputT<T>& in, const T* xc, T* xc_dot) const;
  const SlidingModeGains& gains() const { return gains_; }

 private:
  SlidingModeGains gains_;
};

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
  std::string name() const override { return "adaptive_backstepping"; }
  Diagnostics diagnostics() const override { return {true, true}; }
  int num_states() const override { return settings_.regressor == Regressor::Vector ? 5 : 1; }
  std::vector<std::string> state_names() const override;
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  template <class T>
  LawOutputT<T> law(const LawInputT<T>& in, const T* xc, T* xc_dot) const;
  /// dbar(x) at the controller's immersion; writes num_states() entries.
  void regressor(const ControlInput& in, const Immersion& im, double* dbar) const;
  const Settings& settings() const { return settings_; }

 private:
  Settings settings_;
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
// name (no virtual dispatch) and the compiler fuses law and plant into one right-hand side. The
// laws themselves are laws.hpp's templates.

inline double switching_value(Switching kind, double s, double delta) { return laws::switching_value(kind, s, delta); }

template <class T>
inline ImmersionT<T> ModelBasedController::immersion(const KinematicsT<T>& k, Phase plant_regime) const {
  switch (which_) {
    case ControllerModel::Auto:  // resolved at construction: never reached
    case ControllerModel::Water: return ImmersionT<T>{T(1.0), T(0.0)};
    case ControllerModel::Air: return ImmersionT<T>{T(0.0), T(0.0)};
    case ControllerModel::Scheduled: return model_.immersion(k, plant_regime);
  }
  return ImmersionT<T>{};
}

inline Phase ModelBasedController::regime(Phase plant_regime) const {
  switch (which_) {
    case ControllerModel::Auto:
    case ControllerModel::Water: return Phase::Submerged;
    case ControllerModel::Air: return Phase::Air;
    case ControllerModel::Scheduled: return plant_regime;
  }
  return Phase::Submerged;
}

template <class T>
inline PitchChannelT<T> ModelBasedController::pitch_channel(const LawInputT<T>& in, T* rho_ratio) const {
  const ImmersionT<T> im = immersion(in.kin, in.phase);
  if (rho_ratio != nullptr) *rho_ratio = model_.medium(im).rho / model_.environment().rho_water;
  return model_.pitch_channel(in.t, in.kin, im, regime(in.phase));
}

inline PitchChannel ModelBasedController::pitch_channel(const ControlInput& in) const {
  return model_.pitch_channel(in.t, in.kin, immersion(in), regime(in));
}

inline double ModelBasedController::rho_ratio(const ControlInput& in) const {
  return model_.medium(immersion(in)).rho / model_.environment().rho_water;
}

inline double ModelBasedController::invert(double numerator, double g3h) const {
  return laws::invert(numerator, g3h, coefficients_.limit);
}

namespace detail {
inline LawInputT<double> law_input_of(const ControlInput& in) {
  return {in.t, in.kin, in.phase, in.x[3] - in.z1r, in.x[2] - in.z2r, in.z2r_dot};
}
inline ControlOutput output_of(const LawOutputT<double>& o) {
  ControlOutput out;
  out.delta_cmd = o.delta_cmd;
  out.s = o.s;
  out.lyapunov = o.lyapunov;
  return out;
}
struct TrackingErrors {
  double e1, e2;
};
inline TrackingErrors errors_of(const ControlInput& in) { return {in.x[3] - in.z1r, in.x[2] - in.z2r}; }
}  // namespace detail

template <class T>
inline LawOutputT<T> FeedbackLinearization::law(const LawInputT<T>& in, const T*, T*) const {
  return laws::feedback_linearization(coefficients_, in.e1, in.e2, in.z2r_dot, pitch_channel<T>(in, nullptr));
}
inline ControlOutput FeedbackLinearization::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  return detail::output_of(law(detail::law_input_of(in), xc, xc_dot));
}

template <class T>
inline LawOutputT<T> SlidingModeController::law(const LawInputT<T>& in, const T*, T*) const {
  return laws::sliding_mode(coefficients_, law_options_.switching, in.e1, in.e2, in.z2r_dot, pitch_channel<T>(in, nullptr));
}
inline ControlOutput SlidingModeController::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  return detail::output_of(law(detail::law_input_of(in), xc, xc_dot));
}

inline void AdaptiveBacksteppingSMC::regressor(const ControlInput& in, const Immersion& im, double* dbar) const {
  double d[5];
  laws::regressor(in.kin, d);
  const double r = settings_.density_scaled ? model_.medium(im).rho / model_.environment().rho_water : 1.0;
  if (settings_.regressor == Regressor::Vector) {
    laws::scaled_regressor<5>(law_options_, r, d, dbar);
  } else {
    laws::scaled_regressor<1>(law_options_, r, d, dbar);
  }
}

template <class T>
inline LawOutputT<T> AdaptiveBacksteppingSMC::law(const LawInputT<T>& in, const T* xc, T* xc_dot) const {
  T r;
  const PitchChannelT<T> pc = pitch_channel<T>(in, &r);
  T d[5];
  laws::regressor(in.kin, d);
  const double* phi_ref = settings_.phi_reference.data();
  return settings_.regressor == Regressor::Vector
             ? laws::adaptive_backstepping<5>(coefficients_, law_options_, in.e1, in.e2, in.z2r_dot, pc, r, d, xc, xc_dot, phi_ref)
             : laws::adaptive_backstepping<1>(coefficients_, law_options_, in.e1, in.e2, in.z2r_dot, pc, r, d, xc, xc_dot, phi_ref);
}
inline ControlOutput AdaptiveBacksteppingSMC::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  return detail::output_of(law(detail::law_input_of(in), xc, xc_dot));
}

}  // namespace hsuv
