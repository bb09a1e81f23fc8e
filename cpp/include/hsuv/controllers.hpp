// The paper's control laws and the baselines (the paper's sections 3-4; docs/controllers.md).
//
// Errors and sliding variable: e1 = theta - z1r, e2 = omega - z2r, s = c e1 + e2 (C = [c, 1]).
// Every law that inverts the model computes f3h, g3h from its own nominal Model (the plant may be
// perturbed; the controller never sees it) at the immersion its ControllerModel selects.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <tuple>
#include <type_traits>
#include <utility>

#include "hsuv/controller.hpp"
#include "hsuv/field.hpp"
#include "hsuv/laws.hpp"

namespace hsuv {

/// What a law reads at one instant, on any scalar (ControlInput is its double form).
template <class T>
struct LawInputT {
  T t;
  KinematicsT<T> kin;
  Regime regime;          ///< the plant's regime (the known medium)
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
inline const char* field_owner(FieldsOf<SlidingModeGains>) { return "SlidingModeGains"; }
inline auto field_list(FieldsOf<SlidingModeGains>) {
  using S = SlidingModeGains;
  return std::make_tuple(field("c", &S::c, Bound::Positive, "sliding-surface slope [1/s]"),
                         field("k", &S::k, Bound::NonNegative, "proportional reaching gain [1/s]"),
                         field("q_s", &S::q_s, Bound::NonNegative, "switching gain [rad/s^2]"),
                         field("delta", &S::delta, Bound::Positive, "boundary-layer width [rad/s]"),
                         field("switching", &S::switching, Bound::Any, "sign, boundary_layer or saturation"));
}

/// Base of the laws that invert the nominal model: holds the model and the immersion choice.
class ModelBasedController : public Controller {
 public:
  ModelBasedController(Model model, ControllerModel which);
  const Model& model() const { return model_; }
  ControllerModel controller_model() const { return which_; }  ///< never Auto (resolved at construction)
  /// The controller's (f3h, g3h) at a measured state.
  PitchChannel pitch_channel(const ControlInput& in) const;
  /// The immersion the controller's model uses at a measured state.
  Immersion immersion(const ControlInput& in) const { return immersion(in.kin, in.regime); }
  template <class T>
  ImmersionT<T> immersion(const KinematicsT<T>& k, Regime plant_regime) const;
  /// The regime the controller's model is in: submerged (water), air, or the plant's known
  /// regime (scheduled), so its shed-mass rate acts exactly where the plant's does.
  Regime regime(const ControlInput& in) const { return regime(in.regime); }
  Regime regime(Regime plant_regime) const;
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

/// The laws that invert the nominal model, written once: Derived provides `Settings`, `kName`,
/// the numbers of controller states it may have (`StateCounts`) and the law on any scalar,
///   template <int N, class T, class P>
///   HSUV_INLINE static LawOutputT<T> law_of(const LawCoefficientsT<P>&, const LawOptions&, const LawTermsT<T>&,
///                               const T* xc, T* xc_dot);
/// with N its number of states. This base forms the law's terms from a measured state (the
/// controller model's pitch channel and density ratio, the regressor) for every instance: the
/// double one (evaluate), AutoDiff (linearize_closed_loop) and the lanes kernel's Batch.
template <class Derived>
class ModelBasedLaw : public ModelBasedController {
 public:
  using StateCounts = std::integer_sequence<int, 0>;
  using ModelBasedController::ModelBasedController;
  std::string name() const override { return Derived::kName; }
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const final;
  /// The law on any scalar (evaluate() is its double instance).
  template <class T>
  LawOutputT<T> law(const LawInputT<T>& in, const T* xc, T* xc_dot) const;
  /// f(std::integral_constant<int, N>) for the N of `num_states` among Derived::StateCounts.
  template <class F>
  static decltype(auto) with_state_count(int num_states, F&& f);
};

struct FeedbackLinearizationGains {
  double kp = 40.0;  ///< [1/s^2]
  double kd = 13.0;  ///< [1/s]
  void validate() const;
};
inline const char* field_owner(FieldsOf<FeedbackLinearizationGains>) { return "FeedbackLinearization"; }
inline auto field_list(FieldsOf<FeedbackLinearizationGains>) {
  using S = FeedbackLinearizationGains;
  return std::make_tuple(field("kp", &S::kp, Bound::NonNegative, "proportional gain [1/s^2]"),
                         field("kd", &S::kd, Bound::NonNegative, "derivative gain [1/s]"));
}

/// Baseline: plain feedback linearisation, g3h u = z2r_dot - f3h - kd e2 - kp e1.
/// Defaults kp = c k = 40, kd = c + k = 13 make its linear error dynamics those of the SMC.
class FeedbackLinearization final : public ModelBasedLaw<FeedbackLinearization> {
 public:
  using Settings = FeedbackLinearizationGains;
  static constexpr const char* kName = "feedback_linearization";
  FeedbackLinearization(Model model, Settings settings = {}, ControllerModel which = ControllerModel::Auto);
  Diagnostics diagnostics() const override { return {false, true}; }
  template <int N, class T, class P>
  HSUV_INLINE static LawOutputT<T> law_of(const LawCoefficientsT<P>& c, const LawOptions&, const LawTermsT<T>& in, const T*, T*) {
    return laws::feedback_linearization(c, in.e1, in.e2, in.z2r_dot, in.pc);
  }
  const Settings& settings() const { return settings_; }

 private:
  Settings settings_;
};

/// Model-following nonlinear SMC, eq. (9) corrected: s_dot = -q_s l(s) - k s, i.e.
///   g3h u = z2r_dot - f3h - c e2 - k s - q_s l(s).
class SlidingModeController final : public ModelBasedLaw<SlidingModeController> {
 public:
  using Settings = SlidingModeGains;
  static constexpr const char* kName = "smc";
  SlidingModeController(Model model, Settings settings = {}, ControllerModel which = ControllerModel::Auto);
  Diagnostics diagnostics() const override { return {true, true}; }
  template <int N, class T, class P>
  HSUV_INLINE static LawOutputT<T> law_of(const LawCoefficientsT<P>& c, const LawOptions& o, const LawTermsT<T>& in, const T*, T*) {
    return laws::sliding_mode(c, o.switching, in.e1, in.e2, in.z2r_dot, in.pc);
  }
  const Settings& settings() const { return settings_; }

 private:
  Settings settings_;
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
inline const char* field_owner(FieldsOf<AdaptiveSettings>) { return "AdaptiveBacksteppingSMC"; }
inline auto field_list(FieldsOf<AdaptiveSettings>) {
  using S = AdaptiveSettings;
  return std::make_tuple(
      field("gains", &S::gains, Bound::Any, "the sliding-mode gains"),
      field("gamma", &S::gamma, Bound::NonNegative, "adaptation gain"),
      field("regressor", &S::regressor, Bound::Any, "vector (5 parameters) or scalar (1)"),
      field("scale", &S::scale, Bound::Positive, "regressor scales (make dbar O(1))"),
      field("weights", &S::weights, Bound::Finite, "scalar regressor weights"),
      field("phi_max", &S::phi_max, Bound::Positive, "projection bound on |phihat_j|"),
      field("backstep", &S::backstep, Bound::Any, "keep the -e1 backstepping term"),
      field("density_scaled", &S::density_scaled, Bound::Any, "multiply the regressor by r(sigma_hat)"),
      field("saturation_fade", &S::saturation_fade, Bound::Any, "fade adaptation under saturation"),
      // Only the logged V reads it (1 or 5 entries by the regressor): not a scenario key.
      field("phi_reference", &S::phi_reference, Bound::Finite, "true phi if known: only for the logged V",
            kNotParameter));
}

/// Adaptive backstepping SMC, eqs. (12)-(13) corrected (docs/controllers.md, docs/errata.md):
///   g3h u = z2r_dot - f3h - c e2 - e1 - phihat^T dbar(x) - k s - q_s l(s),
///   phihat_dot = gamma dbar(x) s  (faded under saturation, projected onto |phihat_j| <= phi_max),
/// with V = e1^2/2 + s^2/2 + |phi - phihat|^2/(2 gamma) non-increasing for constant phi.
/// Regressor dbar = r(sigma_hat) d(x)/scale (5 parameters) or r(sigma_hat) sum_j w_j d_j/scale_j
/// (one parameter, as in the paper); r = rho(sigma_hat)/rho_water so a hydrodynamic uncertainty
/// learnt in water is not applied in air.
class AdaptiveBacksteppingSMC final : public ModelBasedLaw<AdaptiveBacksteppingSMC> {
 public:
  using Regressor = AdaptiveRegressor;
  using Settings = AdaptiveSettings;
  using StateCounts = std::integer_sequence<int, 5, 1>;
  static constexpr const char* kName = "adaptive_backstepping";
  AdaptiveBacksteppingSMC(Model model, Settings settings = {}, ControllerModel which = ControllerModel::Auto);
  Diagnostics diagnostics() const override { return {true, true}; }
  int num_states() const override { return settings_.regressor == Regressor::Vector ? 5 : 1; }
  std::vector<std::string> state_names() const override;
  template <int N, class T, class P>
  HSUV_INLINE static LawOutputT<T> law_of(const LawCoefficientsT<P>& c, const LawOptions& o, const LawTermsT<T>& in, const T* xc,
                              T* xc_dot) {
    return laws::adaptive_backstepping<N>(c, o, in.e1, in.e2, in.z2r_dot, in.pc, in.rho_ratio, in.d, xc, xc_dot);
  }
  const Settings& settings() const { return settings_; }

 private:
  Settings settings_;
};

/// Settings of GainScheduledLqr: the LQR weights of the pitch channel and where it is designed.
struct LqrSettings {
  double q_theta = 400.0;  ///< weight of the pitch error e1 [1/rad^2]
  double q_omega = 4.0;    ///< weight of the pitch-rate error e2 [s^2/rad^2]
  double r = 1.0;          ///< weight of the elevator [1/rad^2]
  /// Wetted fractions of the design points, decreasing: water, crossing, air.
  Eigen::Vector3d schedule = Eigen::Vector3d(1.0, 0.5, 0.0);
  double design_speed = 20.0;  ///< speed of the operating points [m/s]
  double design_theta = 0.0;   ///< pitch attitude of the operating points [rad]
  void validate() const;
};
inline const char* field_owner(FieldsOf<LqrSettings>) { return "GainScheduledLqr"; }
inline auto field_list(FieldsOf<LqrSettings>) {
  using S = LqrSettings;
  return std::make_tuple(
      field("q_theta", &S::q_theta, Bound::Positive, "weight of the pitch error [1/rad^2]"),
      field("q_omega", &S::q_omega, Bound::NonNegative, "weight of the pitch-rate error [s^2/rad^2]"),
      field("r", &S::r, Bound::Positive, "weight of the elevator [1/rad^2]"),
      field("schedule", &S::schedule, Bound::UnitInterval, "wetted fractions of the design points, decreasing"),
      field("design_speed", &S::design_speed, Bound::Positive, "speed of the operating points [m/s]"),
      field("design_theta", &S::design_theta, Bound::Finite, "pitch attitude of the operating points [rad]"));
}

/// One point of the gain schedule: the operating point, the pitch channel's linearisation there
/// (e' = A e + B u with A = [[0, 1], [a21, a22]], B = [0, b2]), the stabilising solution P of the
/// Riccati equation A'P + PA - PBB'P/r + Q = 0, the gain K = B'P/r and the closed loop A - BK.
struct LqrDesignPoint {
  double sigma = 1.0;       ///< wetted fraction
  double delta_trim = 0.0;  ///< elevator holding omega_dot = 0 there (within +-delta_max) [rad]
  double a21 = 0.0, a22 = 0.0, b2 = 0.0;
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  Eigen::RowVector2d K = Eigen::RowVector2d::Zero();  ///< [rad/rad, rad s/rad]
  double stiffness = 0.0;   ///< b2 K_1 - a21 [1/s^2]
  double damping = 0.0;     ///< b2 K_2 - a22 [1/s]
  double residual = 0.0;    ///< max |A'P + PA - PBB'P/r + Q| relative to the largest term
};

/// The LQR of the pitch channel's linearisation (a21, a22, b2) for weights Q = diag(q_theta,
/// q_omega) and r, in closed form; throws std::invalid_argument when it has no stabilising
/// solution (no elevator authority, b2 = 0) or the solution fails its residual check.
LqrDesignPoint solve_pitch_lqr(double a21, double a22, double b2, double q_theta, double q_omega, double r);

/// Gain-scheduled LQR on the pitch channel (docs/controllers.md): at each wetted fraction of the
/// schedule, the controller model's pitch channel is linearised at the operating point (speed
/// design_speed along the body axis, attitude design_theta, omega = 0, the CB at the height that
/// gives that wetted fraction, the elevator trimmed) and an LQR designed on e = [e1, e2]. The
/// law imposes the closed loop A - BK of the design nearest in sigma, interpolated linearly:
///   g3h u = z2r_dot - f3h - k_theta(sigma) e1 - k_omega(sigma) e2,
/// i.e. feedback linearisation whose gains are the LQR's closed-loop stiffness and damping. Its
/// sigma is the wetted fraction of the controller's model (1 throughout with model "water").
class GainScheduledLqr final : public ModelBasedLaw<GainScheduledLqr> {
 public:
  using Settings = LqrSettings;
  static constexpr const char* kName = "lqr";
  GainScheduledLqr(Model model, Settings settings = {}, ControllerModel which = ControllerModel::Auto);
  template <int N, class T, class P>
  HSUV_INLINE static LawOutputT<T> law_of(const LawCoefficientsT<P>& c, const LawOptions&, const LawTermsT<T>& in,
                                          const T*, T*) {
    return laws::gain_scheduled_lqr(c, in.e1, in.e2, in.z2r_dot, in.pc, in.rho_ratio);
  }
  const Settings& settings() const { return settings_; }
  /// The design at each point of the schedule, in its order.
  const std::array<LqrDesignPoint, 3>& design() const { return design_; }
  /// The wetted fraction the law schedules on at a measured state (that of the controller's model).
  double scheduled_sigma(const ControlInput& in) const;

 private:
  Settings settings_;
  std::array<LqrDesignPoint, 3> design_;
};

struct PidGains {
  double kp = 2.0;    ///< [rad/rad]
  double ki = 1.0;    ///< [1/s]
  double kd = 0.5;    ///< [s]
  double k_aw = 10.0; ///< anti-windup back-calculation rate [1/s]
  double delta_max = 30.0 * kDegree;  ///< limit the anti-windup assumes [rad]
  void validate() const;
};
inline const char* field_owner(FieldsOf<PidGains>) { return "PidController"; }
inline auto field_list(FieldsOf<PidGains>) {
  using S = PidGains;
  return std::make_tuple(
      field("kp", &S::kp, Bound::NonNegative, "proportional gain [rad/rad]"),
      field("ki", &S::ki, Bound::NonNegative, "integral gain [1/s]"),
      field("kd", &S::kd, Bound::NonNegative, "derivative gain [s]"),
      field("k_aw", &S::k_aw, Bound::NonNegative, "anti-windup back-calculation rate [1/s]"),
      // Scenarios set it from the plant's delta_max: sweep vehicle.delta_max instead.
      field("delta_max", &S::delta_max, Bound::Positive, "limit the anti-windup assumes [rad]", kNotParameter));
}

/// Baseline PID on the pitch error e1 = theta - z1r with back-calculation anti-windup:
///   u = kp e1 + ki I + kd e2,   I_dot = e1 + k_aw (sat(u) - u) / ki.
/// Positive error (nose too high) commands positive elevator (nose down, g3 < 0).
class PidController final : public Controller {
 public:
  using Settings = PidGains;
  static constexpr const char* kName = "pid";
  explicit PidController(Settings settings = {});
  std::string name() const override { return kName; }
  int num_states() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"pid_integral"}; }
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  const Settings& settings() const { return settings_; }

 private:
  Settings settings_;
};

// ------------------------------------------------------------------------------------------------
// The registry of laws: what a ControllerConfig names. The scenario loader, make_controller, the
// parameter names of sweeps, the bindings, the Python facade and the batch engines iterate it;
// adding a law is its template (laws.hpp), its class above and its line in control_laws().

/// Which controller a ControllerConfig builds.
enum class ControllerKind { OpenLoop, FeedbackLinearization, SlidingMode, AdaptiveBackstepping, Pid, Lqr };

/// The settings of every law; ControllerConfig::kind names the one that is built (the others
/// keep their values, so a config can switch law by its kind alone).
struct ControllerConfig {
  ControllerKind kind = ControllerKind::AdaptiveBackstepping;
  ControllerModel model = ControllerModel::Auto;  ///< Auto: the model that fits the plant's density
  FeedbackLinearizationGains feedback_linearization{};
  SlidingModeGains sliding_mode{};  ///< used by SlidingMode
  AdaptiveSettings adaptive{};      ///< used by AdaptiveBackstepping (its .gains are the SMC gains)
  PidGains pid{};
  LqrSettings lqr{};
  double open_loop_elevator = 0.0;  ///< [rad], OpenLoop
};

/// One law of the registry: its class, the kind that names it and the ControllerConfig member
/// holding its settings, with the names Python gives them.
template <class Law>
struct LawEntry {
  using law_type = Law;
  using settings_type = typename Law::Settings;
  ControllerKind kind;
  settings_type ControllerConfig::*settings;
  const char* settings_member;  ///< the member's name (ControllerConfig.<name>)
  const char* class_name;       ///< the law's class in hsuv._core
  const char* settings_class;   ///< its settings' class in hsuv._core
};

/// Laws whose settings nest another law's settings come after it (Python binds them in order).
inline auto control_laws() {
  using C = ControllerConfig;
  using K = ControllerKind;
  return std::make_tuple(
      LawEntry<FeedbackLinearization>{K::FeedbackLinearization, &C::feedback_linearization, "feedback_linearization",
                                      "FeedbackLinearization", "FeedbackLinearizationGains"},
      LawEntry<SlidingModeController>{K::SlidingMode, &C::sliding_mode, "sliding_mode", "SlidingModeController",
                                      "SlidingModeGains"},
      LawEntry<AdaptiveBacksteppingSMC>{K::AdaptiveBackstepping, &C::adaptive, "adaptive", "AdaptiveBacksteppingSMC",
                                        "AdaptiveSettings"},
      LawEntry<PidController>{K::Pid, &C::pid, "pid", "PidController", "PidGains"},
      LawEntry<GainScheduledLqr>{K::Lqr, &C::lqr, "lqr", "GainScheduledLqr", "LqrSettings"});
}

/// f(entry) for each law of the registry, in order.
template <class F>
void for_each_law(F&& f) {
  std::apply([&](const auto&... entries) { (f(entries), ...); }, control_laws());
}

/// Whether a law is written once on any scalar (ModelBasedLaw): the ones the lanes kernel and
/// the closed-loop linearisation run.
template <class Law>
constexpr bool kTemplatedLaw = std::is_base_of_v<ModelBasedLaw<Law>, Law>;

/// The registry's law that `c` is, as f(static_cast<const Law&>(c)); false if none is.
template <class F>
bool visit_law(const Controller& c, F&& f) {
  bool found = false;
  for_each_law([&](const auto& entry) {
    using Law = typename std::decay_t<decltype(entry)>::law_type;
    if (found) return;
    if (const auto* law = dynamic_cast<const Law*>(&c)) {
      found = true;
      f(*law);
    }
  });
  return found;
}

// ------------------------------------------------------------------------------------------------
// The laws' hot path, inline: the simulator calls the final classes' evaluate() by its qualified
// name (no virtual dispatch) and the compiler fuses law and plant into one right-hand side. The
// laws themselves are laws.hpp's templates.

inline double switching_value(Switching kind, double s, double delta) { return laws::switching_value(kind, s, delta); }

template <class T>
inline ImmersionT<T> ModelBasedController::immersion(const KinematicsT<T>& k, Regime plant_regime) const {
  switch (which_) {
    case ControllerModel::Auto:  // resolved at construction: never reached
    case ControllerModel::Water: return ImmersionT<T>{T(1.0), T(0.0)};
    case ControllerModel::Air: return ImmersionT<T>{T(0.0), T(0.0)};
    case ControllerModel::Scheduled: {
      const ImmersionT<T> im = model_.immersion(k, plant_regime);
      // In a sea the plant's regime follows the moving surface and this estimate the still
      // level: the line body's unclipped crossing formula then leaves [0, 1] where the hull
      // meets a wave the still level puts it clear of (a negative density would turn the
      // elevator's sign). There it is the medium the still level says.
      if (model_.sea().active() && model_.options().exit_model == ExitModel::WettedLength) {
        if (value_of(im.sigma) > 1.0) return ImmersionT<T>{T(1.0), T(0.0)};
        if (value_of(im.sigma) < 0.0) return ImmersionT<T>{T(0.0), T(0.0)};
      }
      return im;
    }
  }
  return ImmersionT<T>{};
}

inline Regime ModelBasedController::regime(Regime plant_regime) const {
  switch (which_) {
    case ControllerModel::Auto:
    case ControllerModel::Water: return Regime::Submerged;
    case ControllerModel::Air: return Regime::Air;
    case ControllerModel::Scheduled: return plant_regime;
  }
  return Regime::Submerged;
}

template <class T>
inline PitchChannelT<T> ModelBasedController::pitch_channel(const LawInputT<T>& in, T* rho_ratio) const {
  const ImmersionT<T> im = immersion(in.kin, in.regime);
  if (rho_ratio != nullptr) *rho_ratio = model_.medium(im).rho / model_.environment().rho_water;
  return model_.pitch_channel(in.t, in.kin, im, regime(in.regime));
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
  return {in.t, in.kin, in.regime, in.x[3] - in.z1r, in.x[2] - in.z2r, in.z2r_dot};
}
inline ControlOutput output_of(const LawOutputT<double>& o) {
  ControlOutput out;
  out.delta_cmd = o.delta_cmd;
  out.s = o.s;
  out.lyapunov = o.lyapunov;
  return out;
}
/// f(std::integral_constant<int, N>) for the first N of Counts equal to n (else the last).
template <class F, int First, int... Rest>
decltype(auto) with_count(int n, F&& f, std::integer_sequence<int, First, Rest...>) {
  if constexpr (sizeof...(Rest) == 0) {
    (void)n;
    return f(std::integral_constant<int, First>{});
  } else {
    if (n == First) return f(std::integral_constant<int, First>{});
    return with_count(n, std::forward<F>(f), std::integer_sequence<int, Rest...>{});
  }
}
struct TrackingErrors {
  double e1, e2;
};
inline TrackingErrors errors_of(const ControlInput& in) { return {in.x[3] - in.z1r, in.x[2] - in.z2r}; }
}  // namespace detail

template <class Derived>
template <class T>
inline LawOutputT<T> ModelBasedLaw<Derived>::law(const LawInputT<T>& in, const T* xc, T* xc_dot) const {
  LawTermsT<T> terms;
  terms.e1 = in.e1;
  terms.e2 = in.e2;
  terms.z2r_dot = in.z2r_dot;
  terms.pc = pitch_channel<T>(in, &terms.rho_ratio);
  laws::regressor(in.kin, terms.d);
  return with_state_count(num_states(), [&](auto n) {
    return Derived::template law_of<decltype(n)::value>(coefficients_, law_options_, terms, xc, xc_dot);
  });
}

template <class Derived>
inline ControlOutput ModelBasedLaw<Derived>::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  return detail::output_of(law(detail::law_input_of(in), xc, xc_dot));
}

template <class Derived>
template <class F>
inline decltype(auto) ModelBasedLaw<Derived>::with_state_count(int num_states, F&& f) {
  return detail::with_count(num_states, std::forward<F>(f), typename Derived::StateCounts{});
}

}  // namespace hsuv
