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
#include <utility>

#include "hsuv/params.hpp"

namespace hsuv {

/// How buoyancy, added mass and density change while the hull pierces the surface
/// (docs/model.md, Water exit).
enum class ExitModel {
  WettedLength,  ///< continuous: everything scales with the wetted fraction sigma of the length
  Switch,        ///< the paper's "sudden change": sigma jumps 1 -> 0 when the CB crosses the surface
};

/// Which density the fluid forces use out of the water (docs/model.md, Water exit).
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
  /// conserving (docs/model.md explains the default).
  double kappa = 0.0;
  /// Add the rigid-body y_c inertia coupling the paper's eq. (1) drops (docs/errata.md).
  bool yc_inertia = false;

  void validate() const;
};

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector5 = Eigen::Matrix<double, 5, 1>;

/// Wetted fraction of the length and the axial centroid of the wetted part
/// (line-body model, docs/model.md).
struct Immersion {
  double sigma = 1.0;  ///< 1 fully submerged, 0 clear of the water
  double s_b = 0.0;    ///< axial position of the wetted centroid from O [m]
};

/// Effective quantities at a wetted fraction (model wetted_length, docs/model.md).
struct Medium {
  double sigma = 1.0, s_b = 0.0;
  double rho = 1025.0;  ///< density of the fluid forces [kg/m^3]
  double lambda11 = 0.0, lambda22 = 0.0, lambda26 = 0.0, lambda66 = 0.0;
  double B = 0.0;       ///< buoyancy [N], acting at the wetted centroid
};

/// Inputs to the plant beyond the state: the elevator and plant-only perturbations.
struct PlantInput {
  double delta_e = 0.0;      ///< elevator deflection [rad]
  double pitch_accel = 0.0;  ///< added directly to omega_dot [rad/s^2] (the paper's eq. (10))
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

  /// The switch model's jump at the CB crossing (docs/model.md): integrates
  /// d nu / d sigma = -kappa M(sigma)^-1 Lambda_w nu from sigma = 1 to 0 (to_air) or back, so
  /// kappa = 0 keeps the velocities and kappa = 1 keeps the generalised momentum M nu.
  void apply_switch_jump(double* xb, bool to_air) const;

  // --- dynamics in the integrated (body) coordinates ---------------------------------------------
  /// Affine split of the body accelerations at a given medium and sigma rate.
  BodyAcceleration body_acceleration(double t, const Kinematics& k, const Medium& med, double sigma_dot) const;
  /// xb_dot for the plant in a regime (see immersion(k, regime)).
  void body_derivatives(double t, const double* xb, const PlantInput& input, Phase regime, double* xb_dot) const;
  /// The same from the body state's Kinematics (computed once and shared with the controller:
  /// the hot path of the closed loop; no allocation, no transcendental call).
  void body_derivatives(double t, const Kinematics& k, const PlantInput& input, Phase regime, double* xb_dot) const;
  /// Pitch channel at a chosen immersion (the controller's model may differ from the plant's),
  /// in a regime: as in body_derivatives, the shed-mass rate acts only in the crossing.
  PitchChannel pitch_channel(double t, const Kinematics& k, const Immersion& im, Phase regime) const;
  /// The same in the regime the immersion itself tells (phase_of(sigma)).
  PitchChannel pitch_channel(double t, const Kinematics& k, const Immersion& im) const {
    return pitch_channel(t, k, im, phase_of(im.sigma));
  }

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

  /// The body accelerations in a fixed medium -- sigma exactly 1 (submerged) or 0 (in air),
  /// where no hull crosses the surface, so there is no shed-mass rate and no buoyancy arm -- are,
  /// without yc_inertia, linear in a few terms of the state (the basis of the regressor of
  /// eq. 10):  with tau = [v^2 alpha, v omega, sin(theta), cos(theta), v_x omega],
  ///   v_x_dot   = i00 T(t) + x_drag v^2 + x_weight cos(theta) + x_vyw v_y omega + x_ww omega^2,
  ///   v_y_dot   = vy . tau + vy_u v^2 delta_e,
  ///   omega_dot = w . tau + w_u v^2 delta_e       (so f3 = w . tau, g3 = w_u v^2; eq. 4).
  /// The coefficients are formed once per medium from M(sigma)^-1 and the force coefficients:
  /// the closed loop's right-hand side in water or air then costs a few dozen flops instead of
  /// forming medium, forces and M^-1 afresh (results differ from the general path by rounding;
  /// the lanes kernel uses the same coefficients).
  struct FixedMedium {
    double i00, i12, i22;  ///< M^-1 entries (for added forces)
    double x_drag, x_weight, x_vyw, x_ww;
    double vy[5], vy_u;
    double w[5], w_u;
  };
  /// The fixed-medium form at sigma (nullptr unless sigma is 0 or 1 and yc_inertia is off).
  const FixedMedium* fixed_medium(double sigma) const {
    if (options_.yc_inertia) return nullptr;
    return sigma == 1.0 ? &wet_ : (sigma == 0.0 ? &dry_ : nullptr);
  }

 private:
  Phase regime_of(const Vector6& x) const { return regime_of(x[4], x[3]); }

  VehicleParams vehicle_;
  Environment environment_;
  ModelOptions options_;
  /// Generalised forces (F_x, F_y, M_z) without the elevator and per radian of elevator (Y_d, M_d).
  struct Forces {
    double Fx, Fy, Mz, Yd, Md;
  };
  /// with_fx = false leaves Fx at 0 (the pitch row without yc_inertia does not read it).
  Forces forces(double t, const Kinematics& k, const Medium& med, double sigma_dot, bool with_fx = true) const;

  double G_ = 0.0;    ///< weight [N]
  double B_w_ = 0.0;  ///< buoyancy of the fully wetted hull [N]
  /// M(sigma)^-1 entries without yc_inertia (e = 0: the 2x2 pitch block with D = ac - b^2).
  struct PitchInverse {
    double i00, i11, i12, i22;
  };
  static PitchInverse pitch_inverse(double m11, double a, double b, double c) {
    const double D = a * c - b * b;
    const double det = m11 * D;
    return {D / det, m11 * c / det, -m11 * b / det, m11 * a / det};
  }
  FixedMedium make_fixed_medium(double sigma) const;
  double thrust_at(double t) const {
    return vehicle_.thrust.kind == Thrust::Kind::Constant ? vehicle_.thrust.T0 : vehicle_.thrust.value(t);
  }
  FixedMedium wet_{}, dry_{};
};

// ------------------------------------------------------------------------------------------------
// The hot path, inline so that the closed loop (simulator.cpp) compiles plant and law into one
// right-hand side: no call, no allocation, no transcendental function beyond Kinematics::of_body
// (sqrt, atan2 and one sincos of theta). In water and air the fixed-medium form is used; the
// general path (the crossing, yc_inertia) keeps the evaluation order of the original Eigen code.

inline Kinematics Kinematics::of_body(const double* xb) {
  Kinematics k;
  k.vx = xb[0];
  k.vy = xb[1];
  k.omega = xb[2];
  k.theta = xb[3];
  k.x0 = xb[4];
  k.y0 = xb[5];
  k.v = std::sqrt(k.vx * k.vx + k.vy * k.vy);  // not hypot: |v| is far below 1e150, no overflow
  k.alpha = -std::atan2(k.vy, k.vx);
  k.sin_theta = std::sin(k.theta);
  k.cos_theta = std::cos(k.theta);
  return k;
}


inline Immersion Model::immersion(const Kinematics& k, Phase regime) const {
  if (regime == Phase::Submerged) return Immersion{1.0, 0.0};
  if (regime == Phase::Air || options_.exit_model == ExitModel::Switch) return Immersion{0.0, 0.0};
  const double c = k.cos_theta;
  if (std::abs(c) <= 1e-9) return immersion(k.x0, k.theta);
  Immersion im;
  im.sigma = 0.5 + (environment_.x_s - k.x0) / (vehicle_.L * std::abs(c));
  im.s_b = (c > 0.0 ? 1.0 : -1.0) * (im.sigma - 1.0) * vehicle_.L / 2.0;
  return im;
}

inline Medium Model::medium(const Immersion& im) const {
  Medium med;
  med.sigma = im.sigma;
  med.s_b = im.s_b;
  const double rw = environment_.rho_water, ra = environment_.rho_air;
  med.rho = options_.density == DensityMode::Paper ? rw : ra + im.sigma * (rw - ra);
  med.lambda11 = im.sigma * vehicle_.lambda11;
  med.lambda22 = im.sigma * vehicle_.lambda22;
  med.lambda26 = im.sigma * vehicle_.lambda26;
  med.lambda66 = im.sigma * vehicle_.lambda66;
  med.B = im.sigma * B_w_;
  return med;
}

inline double Model::sigma_rate(const Kinematics& k, Phase regime) const {
  if (options_.exit_model == ExitModel::Switch || regime != Phase::Crossing) return 0.0;
  const double c = k.cos_theta;
  if (std::abs(c) <= 1e-9) return 0.0;
  const double x0_dot = k.vx * c - k.vy * k.sin_theta;
  const double depth = environment_.x_s - k.x0;
  return (-x0_dot + depth * (k.sin_theta / c) * k.omega) / (vehicle_.L * std::abs(c));
}


inline Model::Forces Model::forces(double t, const Kinematics& k, const Medium& med, double sigma_dot,
                                   bool with_fx) const {
  const VehicleParams& p = vehicle_;
  const double chi = options_.yc_inertia ? 1.0 : 0.0;
  const double q = 0.5 * med.rho * k.v * k.v;   // dynamic pressure
  const double qv = 0.5 * med.rho * k.v;        // q * omega_bar = qv * L * omega: regular at v = 0
  const double dG = G_ - med.B;
  const double st = k.sin_theta, ct = k.cos_theta, w = k.omega;
  const double M_B = -med.s_b * med.B * st;     // buoyancy at the wetted centroid

  // Generalised forces without the elevator (F0) and per radian of elevator (Fd).
  Forces f;
  f.Fx = !with_fx ? 0.0 : thrust_at(t) - q * p.S * p.Cx - dG * ct + p.m * (k.vy * w + p.xc * w * w);
  f.Fy = q * p.S * p.Cy_alpha * k.alpha + qv * p.S * p.L * p.Cy_omega * w + dG * st - p.m * k.vx * w +
         chi * p.m * p.yc * w * w;
  f.Mz = q * p.S * p.L * p.mz_alpha * k.alpha + qv * p.S * p.L * p.L * p.mz_omega * w +
         G_ * (p.yc * ct + p.xc * st) + M_B - p.m * p.xc * k.vx * w - chi * p.m * p.yc * k.vy * w;
  if (sigma_dot != 0.0 && options_.kappa != 0.0) {  // shed added-mass momentum (docs/model.md)
    const double ks = options_.kappa * sigma_dot;
    f.Fx -= ks * p.lambda11 * k.vx;
    f.Fy -= ks * (p.lambda22 * k.vy + p.lambda26 * w);
    f.Mz -= ks * (p.lambda26 * k.vy + p.lambda66 * w);
  }
  f.Yd = q * p.S * p.Cy_delta;
  f.Md = q * p.S * p.L * p.mz_delta;
  return f;
}

namespace detail {
/// Closed-form inverse of the symmetric mass matrix [[m11, 0, e], [0, a, b], [e, b, c]]
/// (e = -m yc with yc_inertia, else 0; then it reduces to the 2x2 pitch block with D = ac - b^2).
/// Entries are formed and divided by the determinant exactly as an Eigen `inv << ...; inv /= det`
/// would, so every caller gets the same bits.
struct InverseMass {
  double i00, i01, i02, i11, i12, i22;  // symmetric
};
inline InverseMass inverse_mass(double m11, double a, double b, double c, double e) {
  const double D = a * c - b * b;
  const double det = m11 * D - a * e * e;
  return {D / det, b * e / det, -a * e / det, (m11 * c - e * e) / det, -m11 * b / det, m11 * a / det};
}
/// r0 x + r1 y + r2 z in the evaluation order of Eigen's fixed-size 3x3 matrix-vector product
/// (rows 0-1 as one SIMD packet, left to right; row 2 by a scalar reduction).
inline double dot3(double r0, double r1, double r2, double x, double y, double z) { return r0 * x + r1 * y + r2 * z; }
inline double dot3_last(double r0, double r1, double r2, double x, double y, double z) { return r0 * x + (r1 * y + r2 * z); }
}  // namespace detail


inline void Model::body_derivatives(double t, const Kinematics& k, const PlantInput& input, Phase regime,
                                    double* xb_dot) const {
  const VehicleParams& p = vehicle_;
  const Immersion im = immersion(k, regime);
  const double u = input.delta_e;
  double n0, n1, n2, i02, i12, i22;
  // In the crossing sigma may round to exactly 1 or 0 at its ends, where the shed-mass rate
  // still acts: only the submerged and air regimes are fixed media.
  if (const FixedMedium* fm = regime == Phase::Crossing ? nullptr : fixed_medium(im.sigma)) {
    const double v2 = k.v * k.v, w = k.omega;
    const double tau[5] = {v2 * k.alpha, k.v * w, k.sin_theta, k.cos_theta, k.vx * w};
    n0 = fm->i00 * thrust_at(t) + fm->x_drag * v2 + fm->x_weight * k.cos_theta + fm->x_vyw * (k.vy * w) +
         fm->x_ww * (w * w);
    n1 = fm->vy[0] * tau[0] + fm->vy[1] * tau[1] + fm->vy[2] * tau[2] + fm->vy[3] * tau[3] + fm->vy[4] * tau[4] +
         fm->vy_u * v2 * u;
    n2 = fm->w[0] * tau[0] + fm->w[1] * tau[1] + fm->w[2] * tau[2] + fm->w[3] * tau[3] + fm->w[4] * tau[4] +
         fm->w_u * v2 * u;
    i02 = 0.0;
    i12 = fm->i12;
    i22 = fm->i22;
  } else {
    const Medium med = medium(im);
    const Forces f = forces(t, k, med, sigma_rate(k, regime));
    const double m11 = p.m + med.lambda11, a = p.m + med.lambda22, b = p.m * p.xc + med.lambda26;
    const double c = p.Jz + med.lambda66;
    if (!options_.yc_inertia) {
      // e = 0: the (1,2), (1,3) entries of M^-1 are zeros and drop out of every sum exactly.
      const PitchInverse v = pitch_inverse(m11, a, b, c);
      i02 = 0.0;
      i12 = v.i12;
      i22 = v.i22;
      n0 = v.i00 * f.Fx;
      n1 = v.i11 * f.Fy + v.i12 * f.Mz + (v.i11 * f.Yd + v.i12 * f.Md) * u;
      n2 = v.i12 * f.Fy + v.i22 * f.Mz + (v.i12 * f.Yd + v.i22 * f.Md) * u;
    } else {
      const detail::InverseMass v = detail::inverse_mass(m11, a, b, c, -p.m * p.yc);
      i02 = v.i02;
      i12 = v.i12;
      i22 = v.i22;
      n0 = detail::dot3(v.i00, v.i01, v.i02, f.Fx, f.Fy, f.Mz) + (v.i01 * f.Yd + v.i02 * f.Md) * u;
      n1 = detail::dot3(v.i01, v.i11, v.i12, f.Fx, f.Fy, f.Mz) + (v.i11 * f.Yd + v.i12 * f.Md) * u;
      n2 = detail::dot3_last(v.i02, v.i12, v.i22, f.Fx, f.Fy, f.Mz) + (v.i12 * f.Yd + v.i22 * f.Md) * u;
    }
  }
  if (input.moment != 0.0) {
    n0 += i02 * input.moment;
    n1 += i12 * input.moment;
    n2 += i22 * input.moment;
  }
  n2 += input.pitch_accel;
  xb_dot[0] = n0;
  xb_dot[1] = n1;
  xb_dot[2] = n2;
  xb_dot[3] = k.omega;
  xb_dot[4] = k.vx * k.cos_theta - k.vy * k.sin_theta;  // v cos(theta - alpha)
  xb_dot[5] = k.vx * k.sin_theta + k.vy * k.cos_theta;  // v sin(theta - alpha)
}

inline PitchChannel Model::pitch_channel(double t, const Kinematics& k, const Immersion& im, Phase regime) const {
  // The controller's model. Only the pitch row of M^-1 is formed (f3 = row 2 . F, g3 = row 2 . F_delta).
  if (const FixedMedium* fm = regime == Phase::Crossing ? nullptr : fixed_medium(im.sigma)) {
    const double v2 = k.v * k.v, w = k.omega;
    return {fm->w[0] * (v2 * k.alpha) + fm->w[1] * (k.v * w) + fm->w[2] * k.sin_theta + fm->w[3] * k.cos_theta +
                fm->w[4] * (k.vx * w),
            fm->w_u * v2};
  }
  const VehicleParams& p = vehicle_;
  const Medium med = medium(im);
  const Forces f = forces(t, k, med, sigma_rate(k, regime), options_.yc_inertia);
  const double m11 = p.m + med.lambda11, a = p.m + med.lambda22, b = p.m * p.xc + med.lambda26;
  const double c = p.Jz + med.lambda66;
  if (!options_.yc_inertia) {  // e = 0 (see body_derivatives)
    const PitchInverse v = pitch_inverse(m11, a, b, c);
    return {v.i12 * f.Fy + v.i22 * f.Mz, v.i12 * f.Yd + v.i22 * f.Md};
  }
  const double D = a * c - b * b;
  const double e = -p.m * p.yc;
  const double det = m11 * D - a * e * e;
  const double i02 = -a * e / det, i12 = -m11 * b / det, i22 = m11 * a / det;
  return {detail::dot3_last(i02, i12, i22, f.Fx, f.Fy, f.Mz), i12 * f.Yd + i22 * f.Md};
}


}  // namespace hsuv
