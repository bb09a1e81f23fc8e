// The field lists of the parameter structs: each field declared once, with its name, its
// member, the bound it must satisfy and its doc string (unit in brackets). Its default is the
// value of a default-constructed struct. One list serves validation (check_fields), the parameter
// names of sweeps and Monte Carlo (scenario.cpp), the Python binding (module.cpp binds every
// listed field with a checked setter) and the Python facade (`_core.<Struct>.fields()`).
//
// Adding a field to a struct: declare it in its struct, then add one line to its list below
// (docs/cpp.md, "Adding a parameter"). Cross-field rules (|xc| < L/2, the mass matrix, ...)
// stay in the struct's validate().
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "hsuv/controllers.hpp"
#include "hsuv/model.hpp"
#include "hsuv/params.hpp"
#include "hsuv/perturbation.hpp"
#include "hsuv/reference.hpp"
#include "hsuv/scenario.hpp"
#include "hsuv/simulator.hpp"

namespace hsuv {

/// What a field's value must satisfy (each entry of a vector field). Any: no check of its own
/// (a choice, a flag, a table checked by validate(), a nested struct checked by its validate()).
enum class Bound {
  Any,
  Finite,         ///< finite
  Positive,       ///< finite, > 0
  NonNegative,    ///< finite, >= 0
  PositiveOrInf,  ///< > 0, +inf allowed (no limit)
  UnitInterval,   ///< finite, in [0, 1]
  FiniteOrNaN,    ///< not infinite (NaN means "not given")
};

/// What else a field is.
enum FieldFlags : unsigned {
  kParameter = 1u,  ///< a scalar one may sweep by name (<group>.<field>), if it is a number
  kBound = 2u,      ///< bound to Python
  kDefaultFlags = kParameter | kBound,
  kNotParameter = kBound,  ///< bound, but not a sweep parameter (e.g. set from another field)
  kInternal = 0u,          ///< neither (a test switch)
};

template <class Owner, class T>
struct Field {
  using owner_type = Owner;
  using value_type = T;
  const char* name;
  T Owner::*member;
  Bound bound;
  const char* doc;                  ///< what it is, its unit in brackets
  unsigned flags = kDefaultFlags;
  const char* bound_text = nullptr;  ///< the bound in words when the default wording is not enough

  bool is_parameter() const { return (flags & kParameter) != 0u && std::is_same_v<T, double>; }
  bool is_bound() const { return (flags & kBound) != 0u; }
};

template <class Owner, class T>
constexpr Field<Owner, T> field(const char* name, T Owner::*member, Bound bound, const char* doc,
                                unsigned flags = kDefaultFlags, const char* bound_text = nullptr) {
  return Field<Owner, T>{name, member, bound, doc, flags, bound_text};
}

/// The bound in the words of the error messages ("> 0", "finite", ...); "" for Bound::Any.
inline const char* bound_text(Bound b) {
  switch (b) {
    case Bound::Any: return "";
    case Bound::Finite: return "finite";
    case Bound::Positive: return "> 0";
    case Bound::NonNegative: return ">= 0";
    case Bound::PositiveOrInf: return "> 0";
    case Bound::UnitInterval: return "in [0, 1]";
    case Bound::FiniteOrNaN: return "finite or NaN";
  }
  return "";
}
template <class F>
const char* bound_text(const F& f) {
  return f.bound_text != nullptr ? f.bound_text : bound_text(f.bound);
}

/// The list of each struct: `field_list(FieldsOf<Struct>{})` returns a tuple of Field, in the
/// order of the struct's declaration; `field_owner(FieldsOf<Struct>{})` the owner named in errors.
template <class Owner>
struct FieldsOf {};

namespace detail {
/// Throws "<owner>.<field> must be <bound> (got <value>)" if the value is outside its bound.
inline void check_bound(const std::string& name, double v, Bound b, const char* text) {
  switch (b) {
    case Bound::Any: return;
    case Bound::Finite: return require_finite(name, v);
    case Bound::Positive: return require_positive(name, v);
    case Bound::NonNegative: return require_non_negative(name, v);
    case Bound::PositiveOrInf:
      if (std::isnan(v) || !(v > 0.0)) throw_invalid(name, text, v);
      return;
    case Bound::UnitInterval:
      require_finite(name, v);
      if (v < 0.0 || v > 1.0) throw_invalid(name, text, v);
      return;
    case Bound::FiniteOrNaN:
      if (std::isinf(v)) throw_invalid(name, text, v);
      return;
  }
}

template <class T, class = void>
struct has_validate : std::false_type {};
template <class T>
struct has_validate<T, std::void_t<decltype(std::declval<const T&>().validate())>> : std::true_type {};

template <class T>
struct is_eigen_vector : std::false_type {};
template <int N>
struct is_eigen_vector<Eigen::Matrix<double, N, 1>> : std::true_type {};
}  // namespace detail

/// Calls f(field) for each field of Owner's list, in order.
template <class Owner, class F>
void for_each_field(F&& f) {
  std::apply([&](const auto&... fields) { (f(fields), ...); }, field_list(FieldsOf<Owner>{}));
}

/// The owner named in Owner's error messages ("VehicleParams", "PidController", ...).
template <class Owner>
std::string field_owner() {
  return field_owner(FieldsOf<Owner>{});
}

/// The bound checks of every field of a struct, in the order of its list: the one
/// implementation of the per-field part of validate(). Nested structs are validated by theirs.
template <class Owner>
void check_fields(const Owner& obj) {
  const std::string owner = field_owner<Owner>() + ".";
  for_each_field<Owner>([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    const T& v = obj.*(f.member);
    if constexpr (std::is_floating_point_v<T>) {
      detail::check_bound(owner + f.name, v, f.bound, bound_text(f));
    } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      if (f.bound != Bound::Any && f.bound != Bound::FiniteOrNaN)
        detail::check_bound(owner + f.name, static_cast<double>(v), f.bound, bound_text(f));
    } else if constexpr (detail::is_eigen_vector<T>::value) {
      for (Eigen::Index j = 0; j < v.size(); ++j)
        detail::check_bound(owner + f.name + "[" + std::to_string(j) + "]", v[j], f.bound, bound_text(f));
    } else if constexpr (detail::has_validate<T>::value) {
      v.validate();
    }
  });
}

/// The number fields one may set by name (sweeps, Monte Carlo, uncertainty): name and member,
/// built once.
template <class Owner>
const std::vector<std::pair<const char*, double Owner::*>>& parameter_fields() {
  static const auto fields = [] {
    std::vector<std::pair<const char*, double Owner::*>> out;
    for_each_field<Owner>([&](const auto& f) {
      using T = typename std::decay_t<decltype(f)>::value_type;
      if constexpr (std::is_same_v<T, double>)
        if (f.is_parameter()) out.emplace_back(f.name, f.member);
    });
    return out;
  }();
  return fields;
}

// ------------------------------------------------------------------------------------------------
// The lists. Docs give the unit in brackets; the defaults are those of the structs.

inline const char* field_owner(FieldsOf<Thrust>) { return "Thrust"; }
inline auto field_list(FieldsOf<Thrust>) {
  using S = Thrust;
  return std::make_tuple(
      field("kind", &S::kind, Bound::Any, "constant, ramp or table"),
      field("T0", &S::T0, Bound::Finite, "constant value, or ramp start [N]"),
      field("rate", &S::rate, Bound::Finite, "ramp slope [N/s]: T = T0 + rate t"),
      field("times", &S::times, Bound::Any, "table abscissae [s], strictly increasing"),
      field("values", &S::values, Bound::Any, "table values [N]; linear interpolation, held beyond the ends"));
}

inline const char* field_owner(FieldsOf<VehicleParams>) { return "VehicleParams"; }
inline auto field_list(FieldsOf<VehicleParams>) {
  using S = VehicleParams;
  return std::make_tuple(
      field("m", &S::m, Bound::Positive, "mass [kg]"),
      field("L", &S::L, Bound::Positive, "length, also the reference length [m]"),
      field("d", &S::d, Bound::Positive, "hull diameter [m]"),
      field("S", &S::S, Bound::Positive, "reference area of the coefficients [m^2]"),
      field("V", &S::V, Bound::NonNegative, "displaced volume, fully submerged [m^3]"),
      field("Jz", &S::Jz, Bound::Positive, "pitch moment of inertia about O [kg m^2]"),
      field("xc", &S::xc, Bound::Finite, "CG position in body axes from O, x [m]"),
      field("yc", &S::yc, Bound::Finite, "CG position in body axes from O, y [m]"),
      field("lambda11", &S::lambda11, Bound::NonNegative, "added mass lambda_11, fully wetted [kg]"),
      field("lambda22", &S::lambda22, Bound::NonNegative, "added mass lambda_22, fully wetted [kg]"),
      field("lambda26", &S::lambda26, Bound::Finite, "added mass lambda_26, fully wetted [kg m]"),
      field("lambda66", &S::lambda66, Bound::NonNegative, "added inertia lambda_66, fully wetted [kg m^2]"),
      field("Cx", &S::Cx, Bound::NonNegative, "axial drag coefficient [-]"),
      field("Cy_alpha", &S::Cy_alpha, Bound::Finite, "lift derivative C_y^alpha [1/rad]"),
      field("Cy_delta", &S::Cy_delta, Bound::Finite, "elevator lift derivative C_y^delta [1/rad]"),
      field("Cy_omega", &S::Cy_omega, Bound::Finite, "lift derivative C_y^omega_bar [1/rad]"),
      field("mz_alpha", &S::mz_alpha, Bound::Finite, "pitch-moment derivative m_z^alpha [1/rad]"),
      field("mz_delta", &S::mz_delta, Bound::Finite, "elevator moment derivative m_z^delta [1/rad]"),
      field("mz_omega", &S::mz_omega, Bound::Finite, "pitch damping m_z^omega_bar [1/rad]"),
      field("thrust", &S::thrust, Bound::Any, "thrust profile T(t) [N]"),
      field("delta_max", &S::delta_max, Bound::Positive, "elevator limit [rad]"),
      field("delta_rate_max", &S::delta_rate_max, Bound::PositiveOrInf, "elevator rate limit [rad/s]; inf = none",
            kDefaultFlags, "> 0 (inf = no rate limit)"),
      field("actuator_tau", &S::actuator_tau, Bound::NonNegative, "first-order actuator lag [s]; 0 = none"));
}

inline const char* field_owner(FieldsOf<Environment>) { return "Environment"; }
inline auto field_list(FieldsOf<Environment>) {
  using S = Environment;
  return std::make_tuple(field("rho_water", &S::rho_water, Bound::Positive, "water density [kg/m^3]"),
                         field("rho_air", &S::rho_air, Bound::NonNegative, "air density [kg/m^3]"),
                         field("g", &S::g, Bound::Positive, "gravity [m/s^2]"),
                         field("x_s", &S::x_s, Bound::Finite, "height of the free surface [m]"));
}

inline const char* field_owner(FieldsOf<ModelOptions>) { return "ModelOptions"; }
inline auto field_list(FieldsOf<ModelOptions>) {
  using S = ModelOptions;
  return std::make_tuple(
      field("exit_model", &S::exit_model, Bound::Any, "wetted_length or switch"),
      field("density", &S::density, Bound::Any, "physical or paper"),
      field("kappa", &S::kappa, Bound::UnitInterval, "share of the shed added-mass momentum given back [-]"),
      field("yc_inertia", &S::yc_inertia, Bound::Any, "add the rigid-body y_c inertia coupling"));
}

inline const char* field_owner(FieldsOf<ReferenceModel>) { return "ReferenceModel"; }
inline auto field_list(FieldsOf<ReferenceModel>) {
  using S = ReferenceModel;
  return std::make_tuple(field("k1", &S::k1, Bound::Positive, "wn^2 [1/s^2]"),
                         field("k2", &S::k2, Bound::Positive, "2 zeta wn [1/s]"));
}

inline const char* field_owner(FieldsOf<Command>) { return "Command"; }
inline auto field_list(FieldsOf<Command>) {
  using S = Command;
  return std::make_tuple(
      field("kind", &S::kind, Bound::Any, "sine, step, smooth_step, table or function"),
      field("amplitude", &S::amplitude, Bound::Finite, "sine amplitude, step height [rad]"),
      field("frequency", &S::frequency, Bound::NonNegative, "sine frequency [Hz]"),
      field("offset", &S::offset, Bound::Finite, "added to every kind [rad]"),
      field("t0", &S::t0, Bound::Finite, "step time [s]"),
      // > 0 for a smoothed step only: Command::validate() checks it for that kind.
      field("duration", &S::duration, Bound::Any, "smoothed step rise time [s]"),
      field("times", &S::times, Bound::Any, "table times [s]"),
      field("values", &S::values, Bound::Any, "table values [rad]"));
}

inline const char* field_owner(FieldsOf<Perturbation>) { return "Perturbation"; }
inline auto field_list(FieldsOf<Perturbation>) {
  using S = Perturbation;
  return std::make_tuple(
      field("delta_f3", &S::delta_f3, Bound::Finite, "error of f3 [rad/s^2]"),
      field("delta_g3", &S::delta_g3, Bound::Finite, "error of g3 [rad/s^2 per rad]"),
      field("delta_k3", &S::delta_k3, Bound::Finite, "errors of k31..k35 (units of k3j)"),
      field("phi_amplitude", &S::phi_amplitude, Bound::Finite, "amplitude of phi(t) [rad/s^2]"),
      field("phi_omega", &S::phi_omega, Bound::Finite, "angular frequency of phi(t) [rad/s]"),
      field("phi_scale", &S::phi_scale, Bound::Positive, "scales of the regressor direction of phi"),
      field("phi_weights", &S::phi_weights, Bound::Finite, "weights of the regressor direction of phi"),
      field("density_scaled", &S::density_scaled, Bound::Any, "scale the errors by rho(sigma)/rho_water"),
      field("moment_bias", &S::moment_bias, Bound::Finite, "constant part of M_d [N m]"),
      field("moment_amplitude", &S::moment_amplitude, Bound::Finite, "sinusoidal part of M_d [N m]"),
      field("moment_frequency", &S::moment_frequency, Bound::NonNegative, "frequency of M_d [Hz]"));
}

inline const char* field_owner(FieldsOf<SlidingModeGains>) { return "SlidingModeGains"; }
inline auto field_list(FieldsOf<SlidingModeGains>) {
  using S = SlidingModeGains;
  return std::make_tuple(field("c", &S::c, Bound::Positive, "sliding-surface slope [1/s]"),
                         field("k", &S::k, Bound::NonNegative, "proportional reaching gain [1/s]"),
                         field("q_s", &S::q_s, Bound::NonNegative, "switching gain [rad/s^2]"),
                         field("delta", &S::delta, Bound::Positive, "boundary-layer width [rad/s]"),
                         field("switching", &S::switching, Bound::Any, "sign, boundary_layer or saturation"));
}

inline const char* field_owner(FieldsOf<FeedbackLinearizationGains>) { return "FeedbackLinearization"; }
inline auto field_list(FieldsOf<FeedbackLinearizationGains>) {
  using S = FeedbackLinearizationGains;
  return std::make_tuple(field("kp", &S::kp, Bound::NonNegative, "proportional gain [1/s^2]"),
                         field("kd", &S::kd, Bound::NonNegative, "derivative gain [1/s]"));
}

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
      field("phi_reference", &S::phi_reference, Bound::Finite, "true phi if known: only for the logged V"));
}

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

inline const char* field_owner(FieldsOf<SimulationOptions>) { return "SimulationOptions"; }
inline auto field_list(FieldsOf<SimulationOptions>) {
  using S = SimulationOptions;
  return std::make_tuple(
      field("integrator", &S::integrator, Bound::Any, "rk4, dopri5 or dop853"),
      field("t_end", &S::t_end, Bound::Positive, "end time [s]"),
      field("dt", &S::dt, Bound::Positive, "RK4 step [s]"),
      field("rtol", &S::rtol, Bound::Positive, "DOPRI5 / DOP853 relative tolerance"),
      field("atol", &S::atol, Bound::Positive, "DOPRI5 / DOP853 absolute tolerance"),
      field("max_step", &S::max_step, Bound::PositiveOrInf, "DOPRI5 / DOP853 maximum step [s]"),
      field("control_period", &S::control_period, Bound::NonNegative, "control sample period [s]; 0 = per control_hold"),
      field("control_hold", &S::control_hold, Bound::Any, "auto, step or continuous"),
      field("initial_elevator", &S::initial_elevator, Bound::FiniteOrNaN,
            "where the actuator starts [rad]; NaN = at the first command", kDefaultFlags,
            "finite or NaN (NaN = the first command)"),
      field("t_eval", &S::t_eval, Bound::Any, "output times [s]; empty = a row per step"),
      field("v_min", &S::v_min, Bound::NonNegative, "stop below this speed [m/s]"),
      field("omega_max", &S::omega_max, Bound::Positive, "stop above this |omega| [rad/s]"),
      field("max_steps", &S::max_steps, Bound::Positive, "step budget"),
      field("max_log_rows", &S::max_log_rows, Bound::Positive, "log row budget"),
      field("event_tol", &S::event_tol, Bound::Positive, "event location tolerance [s]"),
      // A property of the Python class, not a scenario key (a scenario's run needs its log):
      // batches choose it themselves.
      field("log", &S::log, Bound::Any, "full (a row per output time) or metrics_only (no log, metrics streamed)",
            kNotParameter),
      field("event_scan_shortcut", &S::event_scan_shortcut, Bound::Any, "skip event scans that cannot hit (tests)",
            kInternal));
}

inline const char* field_owner(FieldsOf<ControllerConfig>) { return "ControllerConfig"; }
inline auto field_list(FieldsOf<ControllerConfig>) {
  using S = ControllerConfig;
  return std::make_tuple(
      field("kind", &S::kind, Bound::Any, "the law"),
      field("model", &S::model, Bound::Any, "the model the law inverts"),
      field("feedback_linearization", &S::feedback_linearization, Bound::Any, "gains of feedback_linearization"),
      field("sliding_mode", &S::sliding_mode, Bound::Any, "gains of smc"),
      field("adaptive", &S::adaptive, Bound::Any, "settings of adaptive_backstepping"),
      field("pid", &S::pid, Bound::Any, "gains of pid"),
      field("open_loop_elevator", &S::open_loop_elevator, Bound::Any, "elevator of open_loop [rad]"));
}

inline const char* field_owner(FieldsOf<VerdictBounds>) { return "VerdictBounds"; }
inline auto field_list(FieldsOf<VerdictBounds>) {
  using S = VerdictBounds;
  return std::make_tuple(
      field("settle_after", &S::settle_after, Bound::NonNegative, "start of the settling window [s]"),
      field("max_e1_settled", &S::max_e1_settled, Bound::Positive, "bound of |e1| in the settling window [rad]"),
      field("max_time_saturated", &S::max_time_saturated, Bound::NonNegative, "bound of the time at the limit [s]"),
      field("max_theta_error", &S::max_theta_error, Bound::Positive, "bound of |theta - theta_c| [rad]"),
      field("max_omega", &S::max_omega, Bound::Positive, "bound of |omega| [rad/s]"));
}

}  // namespace hsuv
