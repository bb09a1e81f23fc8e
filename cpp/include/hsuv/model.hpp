// The longitudinal plant of the paper's eq. (1), corrected (docs/errata.md), with the water exit
// and the affine form / Lie derivatives of eqs. (2)-(4) of docs/model.md.
//
// Public state (the paper's):  x  = [v, alpha, omega_z, theta, x0, y0]
// Integrated state (regular at alpha = 0 and through any attitude): xb = [v_x, v_y, omega_z, theta, x0, y0]
// with v_x = v cos(alpha), v_y = -v sin(alpha). SI units, radians.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>
#include <utility>

#include "hsuv/params.hpp"
#include "hsuv/plant.hpp"

namespace hsuv {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector5 = Eigen::Matrix<double, 5, 1>;

// The double instances of the plant's templated types (plant.hpp).
using Kinematics = KinematicsT<double>;
using Immersion = ImmersionT<double>;
using Medium = MediumT<double>;
using PitchChannel = PitchChannelT<double>;
using PlantInput = PlantInputT<double>;
using PlantCoefficients = PlantCoefficientsT<double>;

/// Body accelerations split affinely in the elevator: nu_dot = drift + control delta_e, with
/// nu = (v_x, v_y, omega_z); `inverse_mass` is M(sigma)^-1 (to add further generalised forces).
struct BodyAcceleration {
  Eigen::Vector3d drift, control;
  Eigen::Matrix3d inverse_mass;
};

class Model {
 public:
  /// Validates all three arguments (std::invalid_argument naming the field).
  explicit Model(VehicleParams vehicle = {}, Environment environment = {}, ModelOptions options = {});

  const VehicleParams& vehicle() const { return vehicle_; }
  const Environment& environment() const { return environment_; }
  const ModelOptions& options() const { return options_; }
  /// The coefficients the templated physics reads (plant.hpp), formed once.
  const PlantCoefficients& coefficients() const { return coef_; }

  // --- water exit ----------------------------------------------------------------------------
  /// Line-body wetted fraction from the CB height x0 and attitude theta (either end first),
  /// clipped to [0, 1].
  Immersion immersion(double x0, double theta) const;
  /// The regime of a state without history: from the clipped sigma (wetted_length) or, in
  /// switch mode, air when the CB is above the surface.
  Regime regime_of(double x0, double theta) const;
  /// The immersion in a known regime (the simulator tracks the regime as a discrete state,
  /// switched at the located surface events). Submerged: 1; air: 0; crossing: the *unclipped*
  /// line-body formula, smooth over the whole crossing, so no integrator stage that lands on an
  /// event evaluates the wrong side of a kink. Switch mode: 1 or 0.
  /// Strip mode: the sections' immersion (physics::strip_immersion) in the crossing.
  template <class T>
  ImmersionT<T> immersion(const KinematicsT<T>& k, Regime regime) const {
    if (regime == Regime::Submerged) return ImmersionT<T>{T(1.0), T(0.0)};
    if (regime == Regime::Air || options_.exit_model == ExitModel::Switch) return ImmersionT<T>{T(0.0), T(0.0)};
    if (options_.exit_model == ExitModel::Strip) return physics::strip_immersion(strip_, coef_.x_s, k);
    return physics::crossing_immersion(coef_, k);
  }
  /// Effective density, added masses and buoyancy at an immersion.
  template <class T>
  MediumT<T> medium(const ImmersionT<T>& im) const {
    return physics::medium(coef_, options_.density, im);
  }
  /// d sigma / dt of the wetted_length model in a regime (0 outside the crossing and in switch mode).
  template <class T>
  T sigma_rate(const KinematicsT<T>& k, Regime regime) const {
    // (the strip model's rates come with its immersion)
    if (options_.exit_model != ExitModel::WettedLength || regime != Regime::Crossing) return T(0.0);
    return physics::crossing_sigma_rate(coef_, k);
  }
  static Regime regime_of(double sigma) { return sigma >= 1.0 ? Regime::Submerged : (sigma <= 0.0 ? Regime::Air : Regime::Crossing); }

  /// Surface events of the body state: [top end, CB, bottom end] heights above x_s [m]. The top
  /// end (the nose in a nose-first exit) reaching 0 is where sigma leaves 1, the CB crossing is
  /// the switch model's event, the bottom end reaching 0 is where sigma reaches 0.
  std::array<double, 3> surface_heights(const double* xb) const;
  /// The strip model's fin events: the heights above x_s of the upper and the lower end of the
  /// fins' chord (fins_reach_surface / fins_leave_surface rising).
  std::array<double, 2> fin_heights(const double* xb) const;
  /// Surface events of the plant: 3 (the hull's), 5 with the strip model's fins.
  int num_surface_events() const { return has_fin_events() ? 5 : 3; }
  bool has_fin_events() const { return options_.exit_model == ExitModel::Strip && !options_.strip_line_body; }
  /// The largest height of a point of the hull above its CB (the event functions' reach) [m].
  double surface_reach() const { return 0.5 * vehicle_.L + strip_.radius; }
  /// The strip model's sections (empty unless exit_model is strip).
  const StripHull& strip_hull() const { return strip_; }
  /// The sea (inactive in still water: the plant then takes its flat-surface paths).
  const Sea& sea() const { return sea_; }
  /// Surface events against the surface at time t: [top end, CB, bottom end] heights above the
  /// local surface x_s + eta(y, t) at each point [m] (surface_heights(xb) in still water).
  std::array<double, 3> surface_heights(double t, const double* xb) const;
  /// Bounds R[0..num_surface_events()) of |d g_i / dt| for the surface events' heights g_i over
  /// a stretch of path on which |x0'| <= rate_x0, |theta'| <= rate_theta, |y0'| <= rate_y0 (what
  /// lets an integrator skip scanning a step for events).
  void surface_event_rates(double rate_x0, double rate_theta, double rate_y0, double* R) const;
  /// The strip model's fin events against the surface at time t: the heights of the fins'
  /// chord ends above the local surface, the upper end (in the still-water sense) first
  /// (fin_heights(xb) in still water).
  std::array<double, 2> fin_heights(double t, const double* xb) const;
  /// The regime of a body state at time t from its surface heights (regime_of(x0, theta) in
  /// still water).
  Regime regime_at(double t, const double* xb) const;
  /// The plant's immersion in a regime at time t: against the moving surface in a sea, else
  /// immersion(k, regime). `sigma_dot` (if given) receives d sigma / dt (sigma_rate in still water).
  template <class T>
  ImmersionT<T> immersion_at(const T& t, const KinematicsT<T>& k, Regime regime, T* sigma_dot = nullptr) const {
    if (!sea_.active()) {
      if (sigma_dot) *sigma_dot = sigma_rate(k, regime);
      return immersion(k, regime);
    }
    if (sigma_dot) *sigma_dot = T(0.0);
    if (regime == Regime::Submerged) return ImmersionT<T>{T(1.0), T(0.0)};
    if (regime == Regime::Air || options_.exit_model == ExitModel::Switch) return ImmersionT<T>{T(0.0), T(0.0)};
    // the strip model's sections each against their local surface (its rates come with it)
    if (options_.exit_model == ExitModel::Strip) {
      if constexpr (std::is_same_v<T, double>) return sea_strip_immersion(t, k);  // out of the hot path's line
      else return physics::sea_strip_immersion(strip_, coef_.x_s, sea_, k, t);
    }
    T rate;
    const ImmersionT<T> im = physics::sea_crossing_immersion(coef_, sea_, k, t, rate);
    if (sigma_dot) *sigma_dot = rate;
    return im;
  }

  /// The strip model's sections against the moving surface (physics::sea_strip_immersion), out of
  /// line: the still-water closed loop inlines immersion_at without it.
  ImmersionT<double> sea_strip_immersion(double t, const Kinematics& k) const;

  /// The regime after surface event `event` (an index of surface_heights) in `direction`, or
  /// `current` if the event changes none: in switch mode only the CB crossing switches.
  Regime regime_after(Regime current, int event, int direction) const {
    if (options_.exit_model == ExitModel::Switch)
      return event == 1 ? (direction > 0 ? Regime::Air : Regime::Submerged) : current;
    if (event == 0) return direction > 0 ? Regime::Crossing : Regime::Submerged;
    if (event == 2) return direction > 0 ? Regime::Air : Regime::Crossing;
    return current;  // the CB crossing is no kink of sigma
  }

  /// The switch model's jump at the CB crossing (docs/model.md): integrates
  /// d nu / d sigma = -kappa M(sigma)^-1 Lambda_w nu from sigma = 1 to 0 (to_air) or back, so
  /// kappa = 0 keeps the velocities and kappa = 1 keeps the generalised momentum M nu.
  void apply_switch_jump(double* xb, bool to_air) const;

  // --- dynamics in the integrated (body) coordinates ---------------------------------------------
  /// Affine split of the body accelerations at a given medium and sigma rate.
  BodyAcceleration body_acceleration(double t, const Kinematics& k, const Medium& med, double sigma_dot) const;
  /// xb_dot for the plant in a regime (see immersion(k, regime)).
  void body_derivatives(double t, const double* xb, const PlantInput& input, Regime regime, double* xb_dot) const;
  /// The same from the body state's Kinematics (computed once and shared with the controller:
  /// the hot path of the closed loop; no allocation). In water and air the fixed-medium form,
  /// in the crossing (and with yc_inertia) the general forces and M(sigma)^-1.
  template <class T>
  void body_derivatives(const T& t, const KinematicsT<T>& k, const PlantInputT<T>& input, Regime regime,
                        T* xb_dot) const;
  /// Pitch channel at a chosen immersion (the controller's model may differ from the plant's),
  /// in a regime: as in body_derivatives, the shed-mass rate acts only in the crossing.
  template <class T>
  PitchChannelT<T> pitch_channel(const T& t, const KinematicsT<T>& k, const ImmersionT<T>& im, Regime regime) const;
  /// The same in the regime the immersion itself tells (regime_of(sigma)).
  PitchChannel pitch_channel(double t, const Kinematics& k, const Immersion& im) const {
    return pitch_channel(t, k, im, regime_of(im.sigma));
  }
  /// The fixed medium of a regime (nullptr in the crossing or with yc_inertia).
  const FixedMediumT<double>* fixed_medium(Regime regime) const {
    if (options_.yc_inertia || regime == Regime::Crossing) return nullptr;
    return regime == Regime::Submerged ? &coef_.wet : &coef_.dry;
  }
  /// T(t) [N]: constant, ramp (templated) or table (double).
  template <class T>
  T thrust_at(const T& t) const;

  /// body_derivatives in a sea's water (in the submerged regime the fixed medium, as the lanes kernel).
  template <class T>
  void sea_body_derivatives(const T& t, const KinematicsT<T>& k, const PlantInputT<T>& input, Regime regime,
                            T* xb_dot) const;

  // --- dynamics in the paper's state (eqs. 1-4) ----------------------------------------------------
  /// x_dot in the public order. Requires v > 0 (alpha is undefined at rest). The regime is
  /// read from the state (regime_of): in switch mode, air when x0 > x_s.
  Vector6 derivatives(double t, const Vector6& x, double delta_e) const;
  /// x_dot = f(x) + g(x) delta_e (eq. 2), 6-vectors: f includes the kinematics, g has zeros there.
  std::pair<Vector6, Vector6> affine(double t, const Vector6& x) const;
  /// (L_f^2 h, L_g L_f h) for h = theta (eq. 4), closed form at the state's own immersion.
  PitchChannel f3_g3(double t, const Vector6& x) const;
  /// Regressor d(x) = [v omega cos(alpha), -v^2 alpha, -v omega, sin(theta), cos(theta)] (eq. 10).
  static Vector5 regressor(const Vector6& x);
  static Vector5 regressor(const Kinematics& k);
  /// Coefficients k31..k35 with f3 = sum k3j d_j (exact for kappa = 0, yc_inertia off and the linear
  /// hydrodynamics; the cross-flow f3 is not in the span of d: docs/model.md).
  Vector5 k3(const Medium& med) const;
  Vector5 k3(const Vector6& x) const;
  double wetted_fraction(const Vector6& x) const;

  /// The Jacobians of the plant at (t, x, delta_e): A = d x_dot / d x (6 x 6) and
  /// B = d x_dot / d delta_e (6 x 1), public state, exact (forward-mode automatic
  /// differentiation of the same equations as derivatives()). The regime is the state's own
  /// (regime_of); in the crossing the derivative of the wetted fraction is included.
  struct Linearization {
    Eigen::Matrix<double, 6, 6> A;
    Vector6 B;
    Vector6 x_dot;  ///< derivatives(t, x, delta_e)
  };
  Linearization linearize(double t, const Vector6& x, double delta_e) const;
  /// The same in the integrated body coordinates xb = [v_x, v_y, omega, theta, x0, y0] in a
  /// given regime (regular at any attitude).
  Linearization linearize_body(double t, const Vector6& xb, double delta_e, Regime regime) const;

  static Vector6 to_body(const Vector6& x);    ///< [v, alpha, ...] -> [v_x, v_y, ...]
  static Vector6 to_public(const Vector6& xb); ///< [v_x, v_y, ...] -> [v, alpha, ...]
  /// Public-state derivative from body state and body derivative (v > 0).
  static Vector6 public_rate(const Vector6& xb, const Vector6& xb_dot);

 private:
  Regime regime_of(const Vector6& x) const { return regime_of(x[4], x[3]); }

  VehicleParams vehicle_;
  Environment environment_;
  ModelOptions options_;
  PlantCoefficients coef_;
  StripHull strip_;
  Sea sea_;
};

// ------------------------------------------------------------------------------------------------
// The hot path, inline so that the closed loop (simulator.cpp) compiles plant and law into one
// right-hand side.

template <class T>
inline T Model::thrust_at(const T& t) const {
  if (vehicle_.thrust.kind == Thrust::Kind::Table) return T(vehicle_.thrust.value(value_of(t)));
  return physics::thrust(coef_, vehicle_.thrust.kind == Thrust::Kind::Ramp, t);
}

template <class T>
inline void Model::body_derivatives(const T& t, const KinematicsT<T>& k, const PlantInputT<T>& input, Regime regime,
                                    T* xb_dot) const {
  if constexpr (!is_batch<T>::value) {
    if (sea_.active() && regime != Regime::Air) return sea_body_derivatives(t, k, input, regime, xb_dot);
  }
  // In the crossing sigma may round to exactly 1 or 0 at its ends, where the shed-mass rate
  // still acts: only the submerged and air regimes are fixed media.
  const T thrust_now = thrust_at(t);
  BodyAccelerationT<T> a;
  if (const FixedMediumT<double>* fm = fixed_medium(regime)) {
    a = physics::fixed_acceleration(*fm, options_.hydrodynamics, thrust_now, k, input.delta_e);
  } else {
    const MediumT<T> med = medium(immersion(k, regime));
    a = physics::general_acceleration(coef_, options_, thrust_now, k, med, sigma_rate(k, regime), input.delta_e);
  }
  physics::body_rates(a, input, value_of(input.moment) != 0.0, k, xb_dot);
}

template <class T>
inline void Model::sea_body_derivatives(const T& t, const KinematicsT<T>& k, const PlantInputT<T>& input,
                                        Regime regime, T* xb_dot) const {
  // The water's motion at the wetted centroid (the CB when submerged), in body axes.
  const bool has_moment = value_of(input.moment) != 0.0;
  if (const FixedMediumT<double>* fm = fixed_medium(regime)) {  // submerged: the fixed medium (the lanes' form)
    const physics::RelativeFlowT<T> r = physics::relative_flow(k, sea_.flow(T(k.x0 - coef_.x_s), k.y0, t));
    BodyAccelerationT<T> a =
        physics::fixed_acceleration(*fm, options_.hydrodynamics, thrust_at(t), k, r.flow, input.delta_e);
    physics::add_water_acceleration(*fm, r.a_x, r.a_y, a);
    return physics::body_rates(a, input, has_moment, k, xb_dot);
  }
  T sigma_dot;
  const MediumT<T> med = medium(immersion_at(t, k, regime, &sigma_dot));
  const physics::RelativeFlowT<T> r = physics::relative_flow(
      k, sea_.flow(T(k.x0 + med.s_b * k.cos_theta - coef_.x_s), T(k.y0 + med.s_b * k.sin_theta), t));
  physics::ForcesT<T> f = physics::forces(coef_, options_, thrust_at(t), k, r.flow, med, sigma_dot, true);
  // The water's acceleration: the Froude-Krylov force of the wave's pressure gradient on the
  // wetted volume (at its centroid) and the added mass's reaction to it (docs/model.md, Waves).
  const T rho_V = med.sigma * coef_.displaced_mass;
  f.Fx += (rho_V + med.lambda11) * r.a_x;
  f.Fy += (rho_V + med.lambda22) * r.a_y;
  f.Mz += (med.lambda26 + rho_V * med.s_b) * r.a_y;
  physics::body_rates(physics::acceleration_of(f, coef_, options_, med, input.delta_e), input, has_moment, k,
                      xb_dot);
}

template <class T>
inline PitchChannelT<T> Model::pitch_channel(const T& t, const KinematicsT<T>& k, const ImmersionT<T>& im,
                                             Regime regime) const {
  // The controller's model. Only the pitch row of M^-1 is formed.
  if (!options_.yc_inertia && regime != Regime::Crossing) {
    const double sigma = value_of(im.sigma);
    if (sigma == 1.0) return physics::fixed_pitch_channel(coef_.wet, options_.hydrodynamics, k);
    if (sigma == 0.0) return physics::fixed_pitch_channel(coef_.dry, options_.hydrodynamics, k);
  }
  return physics::general_pitch_channel(coef_, options_, thrust_at(t), k, medium(im), sigma_rate(k, regime));
}

}  // namespace hsuv
