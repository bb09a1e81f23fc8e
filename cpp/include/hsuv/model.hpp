// The longitudinal plant of the paper's eq. (1), corrected (SPEC section 3), with the water exit of
// SPEC section 4 and the affine form / Lie derivatives of eqs. (2)-(4) (SPEC section 5).
//
// Public state (the paper's):  x  = [v, alpha, omega_z, theta, x0, y0]
// Integrated state (regular at alpha = 0 and through any attitude): xb = [v_x, v_y, omega_z, theta, x0, y0]
// with v_x = v cos(alpha), v_y = -v sin(alpha). SI units, radians.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <array>
#include <utility>

#include "hsuv/params.hpp"

namespace hsuv {

/// How buoyancy, added mass and density change while the hull pierces the surface (SPEC section 4).
enum class ExitModel {
  WettedLength,  ///< continuous: everything scales with the wetted fraction sigma of the length
  Switch,        ///< the paper's "sudden change": sigma jumps 1 -> 0 when the CB crosses the surface
};

/// Which density the fluid forces use out of the water (SPEC section 4).
enum class DensityMode {
  Physical,  ///< rho = rho_air + sigma (rho_water - rho_air): the honest physics
  Paper,     ///< rho = rho_water always: reproduces the paper's simulations
};

/// Where the hull is. Codes are stable (they appear in logs): 0, 1, 2.
enum class Phase : int { Submerged = 0, Crossing = 1, Air = 2 };

struct ModelOptions {
  ExitModel exit_model = ExitModel::WettedLength;
  DensityMode density = DensityMode::Physical;
  /// Share of the shed added-mass momentum given back to the body, in [0, 1]: 0 (default) the shed
  /// fluid keeps its momentum, 1 the paper's momentum form d[(M + Lambda) nu]/dt = F, 0.5 energy
  /// conserving (SPEC section 4, DERIVATION 5.3).
  double kappa = 0.0;
  /// Add the rigid-body y_c inertia coupling the paper's eq. (1) drops (SPEC section 3).
  bool yc_inertia = false;

  void validate() const;
};

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector5 = Eigen::Matrix<double, 5, 1>;

/// Wetted fraction of the length and the axial centroid of the wetted part (SPEC section 4).
struct Immersion {
  double sigma = 1.0;  ///< 1 fully submerged, 0 clear of the water
  double s_b = 0.0;    ///< axial position of the wetted centroid from O [m]
};

/// Effective quantities at a wetted fraction (SPEC section 4, model wetted_length).
struct Medium {
  double sigma = 1.0, s_b = 0.0;
  double rho = 1025.0;  ///< density of the fluid forces [kg/m^3]
  double lambda11 = 0.0, lambda22 = 0.0, lambda26 = 0.0, lambda66 = 0.0;
  double B = 0.0;       ///< buoyancy [N], acting at the wetted centroid
};

/// Inputs to the plant beyond the state: the elevator and plant-only perturbations.
struct PlantInput {
  double delta_e = 0.0;      ///< elevator deflection [rad]
  double pitch_accel = 0.0;  ///< added directly to omega_dot [rad/s^2] (SPEC section 7)
  double moment = 0.0;       ///< disturbance pitch moment M_d added to M_z [N m]
};

/// The pitch channel in normal form (eqs. 3-4): omega_dot = f3 + g3 delta_e.
struct PitchChannel {
  double f3 = 0.0;  ///< L_f^2 h [rad/s^2]
  double g3 = 0.0;  ///< L_g L_f h [rad/s^2 per rad]; < 0 for v > 0
};

/// Trigonometric and speed terms of a body state, computed once per evaluation.
struct Kinematics {
  double vx, vy, omega, theta, x0, y0;
  double v, alpha, sin_theta, cos_theta;
  static Kinematics of_body(const double* xb);
};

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

  // --- water exit ----------------------------------------------------------------------------
  /// Line-body wetted fraction from the CB height x0 and attitude theta (either end first),
  /// clipped to [0, 1].
  Immersion immersion(double x0, double theta) const;
  /// The regime of a state without history: from the clipped sigma (wetted_length) or, in
  /// switch mode, air when the CB is above the surface.
  Phase regime_of(double x0, double theta) const;
  /// The immersion in a known regime (the simulator tracks the regime as a discrete state,
  /// switched at the located surface events). Submerged: 1; air: 0; crossing: the *unclipped*
  /// line-body formula, smooth over the whole crossing, so no integrator stage that lands on an
  /// event evaluates the wrong side of a kink. Switch mode: 1 or 0.
  Immersion immersion(const Kinematics& k, Phase regime) const;
  /// Effective density, added masses and buoyancy at an immersion.
  Medium medium(const Immersion& im) const;
  /// d sigma / dt of the wetted_length model in a regime (0 outside the crossing and in switch mode).
  double sigma_rate(const Kinematics& k, Phase regime) const;
  static Phase phase_of(double sigma) { return sigma >= 1.0 ? Phase::Submerged : (sigma <= 0.0 ? Phase::Air : Phase::Crossing); }

  /// Surface events of the body state: [top end, CB, bottom end] heights above x_s [m]. The top
  /// end (the nose in a nose-first exit) reaching 0 is where sigma leaves 1, the CB crossing is
  /// the switch model's event, the bottom end reaching 0 is where sigma reaches 0.
  std::array<double, 3> surface_heights(const double* xb) const;

  /// The switch model's jump at the CB crossing (SPEC section 4): integrates
  /// d nu / d sigma = -kappa M(sigma)^-1 Lambda_w nu from sigma = 1 to 0 (to_air) or back, so
  /// kappa = 0 keeps the velocities and kappa = 1 keeps the generalised momentum M nu.
  void apply_switch_jump(double* xb, bool to_air) const;

  // --- dynamics in the integrated (body) coordinates ---------------------------------------------
  /// Affine split of the body accelerations at a given medium and sigma rate.
  BodyAcceleration body_acceleration(double t, const Kinematics& k, const Medium& med, double sigma_dot) const;
  /// xb_dot for the plant in a regime (see immersion(k, regime)).
  void body_derivatives(double t, const double* xb, const PlantInput& input, Phase regime, double* xb_dot) const;
  /// Pitch channel at a chosen immersion (the controller's model may differ from the plant's).
  PitchChannel pitch_channel(double t, const Kinematics& k, const Immersion& im) const;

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
  /// Coefficients k31..k35 with f3 = sum k3j d_j (exact for kappa = 0 and yc_inertia off).
  Vector5 k3(const Medium& med) const;
  Vector5 k3(const Vector6& x) const;
  double wetted_fraction(const Vector6& x) const;

  static Vector6 to_body(const Vector6& x);    ///< [v, alpha, ...] -> [v_x, v_y, ...]
  static Vector6 to_public(const Vector6& xb); ///< [v_x, v_y, ...] -> [v, alpha, ...]
  /// Public-state derivative from body state and body derivative (v > 0).
  static Vector6 public_rate(const Vector6& xb, const Vector6& xb_dot);

 private:
  Phase regime_of(const Vector6& x) const { return regime_of(x[4], x[3]); }

  VehicleParams vehicle_;
  Environment environment_;
  ModelOptions options_;
  double G_ = 0.0;    ///< weight [N]
  double B_w_ = 0.0;  ///< buoyancy of the fully wetted hull [N]
};

}  // namespace hsuv
