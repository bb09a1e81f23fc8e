// The plant written once (docs/model.md; docs/cpp.md, "One source"): kinematics, the wetted
// fraction and its rate, the medium, the forces, the fixed-medium form and the mass-matrix
// inverse, as templates on the state scalar T and the parameter scalar P (hsuv/scalar.hpp).
// `Model` (model.hpp) is the double instance; the lanes kernel instantiates the same functions on
// Batch (one run per lane, so P = T there); Model::linearize on AutoDiff (P = double).
//
// Every expression keeps one evaluation order, so each instance computes the same bits as
// the double one, lane by lane.
#pragma once

#include <vector>

#include "hsuv/params.hpp"
#include "hsuv/scalar.hpp"
#include "hsuv/sea.hpp"

namespace hsuv {

/// How buoyancy, added mass and density change while the hull pierces the surface
/// (docs/model.md, Water exit).
enum class ExitModel {
  WettedLength,  ///< continuous: everything scales with the wetted fraction sigma of the length
  Switch,        ///< the paper's "sudden change": sigma jumps 1 -> 0 when the CB crosses the surface
  Strip,         ///< strip theory: the hull as sections, each with its own immersion; the fins at their station
};

/// Which density the fluid forces use out of the water (docs/model.md, Water exit).
enum class DensityMode {
  Physical,  ///< rho = rho_air + sigma (rho_water - rho_air): the honest physics
  Paper,     ///< rho = rho_water always: reproduces the paper's simulations
};

/// How the fluid forces depend on the flow angle alpha (docs/model.md, Hydrodynamics).
enum class Hydrodynamics {
  Linear,     ///< the paper's derivatives: C_y = C_y^alpha alpha, m_z = m_z^alpha alpha (small alpha)
  CrossFlow,  ///< the whole circle: potential part in sin(alpha) cos(alpha), viscous cross-flow
              ///< drag in sin(alpha)|sin(alpha)| at the planform centroid, axial drag in cos|cos|
};

/// Where the hull is: the discrete state of the exit, switched at the located surface events.
/// Codes are stable (they appear in logs): 0, 1, 2.
enum class Regime : int { Submerged = 0, Crossing = 1, Air = 2 };

struct ModelOptions {
  ExitModel exit_model = ExitModel::WettedLength;
  DensityMode density = DensityMode::Physical;
  /// Share of the shed added-mass momentum given back to the body, in [0, 1]: 0 (default) the shed
  /// fluid keeps its momentum, 1 the paper's momentum form d[(M + Lambda) nu]/dt = F, 0.5 energy
  /// conserving (docs/model.md explains the default).
  double kappa = 0.0;
  /// Add the rigid-body y_c inertia coupling the paper's eq. (1) drops (docs/errata.md).
  bool yc_inertia = false;
  /// The fluid forces' dependence on alpha: the paper's linear derivatives (default) or the
  /// cross-flow model at every attitude (docs/model.md).
  Hydrodynamics hydrodynamics = Hydrodynamics::Linear;
  /// Sections of the strip model (exit_model strip; docs/model.md, Strip theory).
  int strip_sections = 24;
  /// The strip model's line-body limit: sections as segments of the axis carrying equal shares of
  /// the added masses, the elevator on the hull's wetted fraction. It is the wetted_length model
  /// computed section by section (a check of the strip mechanism).
  bool strip_line_body = false;

  void validate() const;
};

/// Trigonometric and speed terms of a body state xb = [v_x, v_y, omega_z, theta, x0, y0],
/// computed once per evaluation.
template <class T>
struct KinematicsT {
  T vx, vy, omega, theta, x0, y0;
  T v, alpha, sin_theta, cos_theta;
  HSUV_INLINE static KinematicsT of_body(const T* xb) {
    KinematicsT k;
    k.vx = xb[0];
    k.vy = xb[1];
    k.omega = xb[2];
    k.theta = xb[3];
    k.x0 = xb[4];
    k.y0 = xb[5];
    k.v = math::sqrt(k.vx * k.vx + k.vy * k.vy);  // not hypot: |v| is far below 1e150, no overflow
    k.alpha = -math::atan2(k.vy, k.vx);
    math::sincos(k.theta, k.sin_theta, k.cos_theta);
    return k;
  }
};

/// Wetted fraction of the length and the axial centroid of the wetted part (line-body model).
/// The strip model (strip = true) sets the fields below it too; sigma is then the hull's wetted
/// volume share and s_b the axial centroid of the submerged volume.
template <class T>
struct ImmersionT {
  T sigma = T(1.0);  ///< 1 fully submerged, 0 clear of the water
  T s_b = T(0.0);    ///< axial position of the wetted centroid from O [m]
  bool strip = false;
  T sigma_fin = T(1.0);   ///< wetted share of the fins' chord
  T arm_axial = T(0.0), arm_lateral = T(0.0);  ///< buoyancy moment M_B = -B_w (arm_axial sin + arm_lateral cos) [m]
  T lambda22 = T(0.0), lambda26 = T(0.0), lambda66 = T(0.0);  ///< sums over the wetted sections
  T sigma_dot = T(0.0), lambda22_dot = T(0.0), lambda26_dot = T(0.0), lambda66_dot = T(0.0);  ///< their rates
};

/// The strip model's hull (exit_model strip; docs/model.md, Strip theory), formed once from the
/// vehicle (strip_hull()): N equal sections of the length, each with V/N of the displaced volume
/// and its fully wetted sectional added masses; the fins' chord on the axis.
struct StripHull {
  int n = 0;
  double h = 0.0;         ///< section length L / N [m]
  double radius = 0.0;    ///< section radius d / 2 [m] (0 for line-body sections)
  bool line_body = false;  ///< ModelOptions::strip_line_body
  std::vector<double> station;       ///< section centres from O [m], increasing
  std::vector<double> a22, a26, a66;  ///< fully wetted sectional added masses (their sums: lambda22, 26, 66)
  double fin_station = 0.0, fin_half_chord = 0.0;  ///< [m]
};

/// Effective quantities at a wetted fraction (model wetted_length, docs/model.md).
template <class T>
struct MediumT {
  T sigma = T(1.0), s_b = T(0.0);
  T rho = T(1025.0);  ///< density of the fluid forces [kg/m^3]
  T lambda11 = T(0.0), lambda22 = T(0.0), lambda26 = T(0.0), lambda66 = T(0.0);
  T B = T(0.0);       ///< buoyancy [N], acting at the wetted centroid
  T rho_fin = T(1025.0);  ///< density of the elevator force [kg/m^3] (rho unless strip)
  // The strip model's (strip = true): buoyancy arms and the added masses' rates (see ImmersionT).
  bool strip = false;
  T arm_axial = T(0.0), arm_lateral = T(0.0);
  T lambda11_dot = T(0.0), lambda22_dot = T(0.0), lambda26_dot = T(0.0), lambda66_dot = T(0.0);
};

/// The pitch channel in normal form (eqs. 3-4): omega_dot = f3 + g3 delta_e.
template <class T>
struct PitchChannelT {
  T f3 = T(0.0);  ///< L_f^2 h [rad/s^2]
  T g3 = T(0.0);  ///< L_g L_f h [rad/s^2 per rad]; < 0 for v > 0
};

/// Inputs to the plant beyond the state: the elevator and plant-only perturbations.
template <class T>
struct PlantInputT {
  T delta_e = T(0.0);      ///< elevator deflection [rad]
  T pitch_accel = T(0.0);  ///< added directly to omega_dot [rad/s^2] (the paper's eq. (10))
  T moment = T(0.0);       ///< disturbance pitch moment M_d added to M_z [N m]
};

/// The body accelerations in a fixed medium -- sigma exactly 1 (submerged) or 0 (in air), where
/// no hull crosses the surface, so there is no shed-mass rate and no buoyancy arm -- are, without
/// yc_inertia, linear in a few terms of the state (the basis of the regressor of eq. 10): with
/// tau = [v^2 alpha, v omega, sin(theta), cos(theta), v_x omega],
///   v_x_dot   = i00 T(t) + x_drag v^2 + x_weight cos(theta) + x_vyw v_y omega + x_ww omega^2,
///   v_y_dot   = vy . tau + vy_u v^2 delta_e,
///   omega_dot = w . tau + w_u v^2 delta_e       (so f3 = w . tau, g3 = w_u v^2; eq. 4).
/// The coefficients are formed once per medium from M(sigma)^-1 and the force coefficients.
/// With the cross-flow hydrodynamics the same coefficients multiply a longer basis, still
/// polynomial in the body velocities: v^2 alpha becomes -v_x v_y (= v^2 sin(alpha) cos(alpha)),
/// the drag's v^2 becomes v_x |v_x|, and the cross-flow term -v_y |v_y| (= v^2 sin|sin|) enters
/// with vy_cf and w_cf.
template <class P>
struct FixedMediumT {
  P i00, i12, i22;  ///< M^-1 entries (for added forces)
  P x_drag, x_weight, x_vyw, x_ww;
  P vy[5], vy_u;
  P w[5], w_u;
  P vy_cf, w_cf;  ///< coefficients of -v_y |v_y| (cross-flow hydrodynamics only)
  /// Coefficients of the water's acceleration in body axes (a_x, a_y) in a sea: its Froude-Krylov
  /// force on the wetted volume and the added mass's reaction, through M^-1.
  P x_ax, vy_ay, w_ay;
  P rho_ratio;  ///< rho / rho_water of the medium (scales the hydrodynamic perturbations)

  template <class Self, class F>
  static void for_each_field(Self& s, F&& f) {
    f(s.i00), f(s.i12), f(s.i22), f(s.x_drag), f(s.x_weight), f(s.x_vyw), f(s.x_ww);
    for (auto& x : s.vy) f(x);
    f(s.vy_u);
    for (auto& x : s.w) f(x);
    f(s.w_u), f(s.vy_cf), f(s.w_cf), f(s.x_ax), f(s.vy_ay), f(s.w_ay), f(s.rho_ratio);
  }
};

/// A plant's coefficients: the vehicle's, the environment's and what follows from them, formed
/// once (plant_coefficients()). Thrust: constant or ramp, T(t) = thrust0 + thrust_rate t.
template <class P>
struct PlantCoefficientsT {
  P m, L, S, Jz, xc, yc, lambda11, lambda22, lambda26, lambda66;
  P Cx, Cy_alpha, Cy_delta, Cy_omega, mz_alpha, mz_delta, mz_omega;
  P cf_force, cf_moment;  ///< eta C_dc S_p [m^2] and eta C_dc S_p x_p [m^3]: the cross-flow drag
  P thrust0, thrust_rate;
  P rho_water, rho_air, x_s, kappa;
  P G;      ///< weight [N]
  P B_w;    ///< buoyancy of the fully wetted hull [N]
  P displaced_mass;  ///< rho_water V: the water the fully wetted hull displaces [kg]
  P m_xc;   ///< m x_c [kg m]
  FixedMediumT<P> wet, dry;  ///< sigma = 1 and sigma = 0 (without yc_inertia)

  template <class Self, class F>
  static void for_each_field(Self& s, F&& f) {
    f(s.m), f(s.L), f(s.S), f(s.Jz), f(s.xc), f(s.yc), f(s.lambda11), f(s.lambda22), f(s.lambda26), f(s.lambda66);
    f(s.Cx), f(s.Cy_alpha), f(s.Cy_delta), f(s.Cy_omega), f(s.mz_alpha), f(s.mz_delta), f(s.mz_omega);
    f(s.cf_force), f(s.cf_moment);
    f(s.thrust0), f(s.thrust_rate), f(s.rho_water), f(s.rho_air), f(s.x_s), f(s.kappa), f(s.G), f(s.B_w),
        f(s.displaced_mass), f(s.m_xc);
    FixedMediumT<P>::for_each_field(s.wet, f);
    FixedMediumT<P>::for_each_field(s.dry, f);
  }
};

/// Body accelerations nu_dot = (n0, n1, n2) of nu = (v_x, v_y, omega_z) and the third column of
/// M^-1 (i02, i12, i22), which maps an added pitch moment.
template <class T>
struct BodyAccelerationT {
  T n0, n1, n2;
  T i02, i12, i22;
};

namespace physics {

/// The line-body immersion in the crossing regime: the *unclipped* formula, smooth over the whole
/// crossing (no integrator stage that lands on an event evaluates the wrong side of a kink).
/// A hull within 1e-9 of horizontal is all in or all out (sigma undefined).
template <class T, class P>
HSUV_INLINE ImmersionT<T> crossing_immersion(const PlantCoefficientsT<P>& pc, const KinematicsT<T>& k) {
  const T c = k.cos_theta;
  const T depth = pc.x_s - k.x0;
  const auto horizontal = math::abs(c) <= 1e-9;
  ImmersionT<T> im;
  const T denominator = pc.L * math::abs(math::select(horizontal, T(1.0), c));
  im.sigma = math::select(horizontal, math::select(depth > 0.0, T(1.0), T(0.0)), 0.5 + depth / denominator);
  const T side = math::select(c > 0.0, T(1.0), T(-1.0));
  im.s_b = math::select(horizontal, T(0.0), side * (im.sigma - 1.0) * pc.L / 2.0);
  return im;
}

/// Half the line body's extent along the surface's normal at attitude theta: the ends' height
/// above the CB, L |cos(theta)| / 2. The surface events are the heights of the top end, the CB
/// and the bottom end, h + half, h and h - half, with h = x0 - x_s (Model::surface_heights; the
/// strip model's end rims add r |sin(theta)|).
template <class T, class P>
HSUV_INLINE T hull_half_extent(const P& L, const T& cos_theta) {
  return 0.5 * L * math::abs(cos_theta);
}

/// d sigma / dt of the crossing (0 for a horizontal hull).
template <class T, class P>
HSUV_INLINE T crossing_sigma_rate(const PlantCoefficientsT<P>& pc, const KinematicsT<T>& k) {
  const T c = k.cos_theta;
  const auto horizontal = math::abs(c) <= 1e-9;
  const T cc = math::select(horizontal, T(1.0), c);
  const T x0_dot = k.vx * cc - k.vy * k.sin_theta;
  const T depth = pc.x_s - k.x0;
  const T rate = (-x0_dot + depth * (k.sin_theta / cc) * k.omega) / (pc.L * math::abs(cc));
  return math::select(horizontal, T(0.0), rate);
}

/// The strip model's immersion (docs/model.md, Strip theory) on the double and AutoDiff
/// instances (its branches are on values: it is never run on lanes, whose runs take the double
/// Model at the surface). Every section's wetted share is a function of the surface height at
/// the section (`surface`, the plane x0 = surface here).
namespace strip {
/// Submerged share of a circle whose centre lies u radii below the surface line (u in [-1, 1]).
template <class T>
HSUV_INLINE T disc_share(const T& u) {
  const T q = 1.0 - u * u;
  if (!(value_of(q) > 0.0)) return T(value_of(u) > 0.0 ? 1.0 : 0.0);
  return (math::acos(-u) + u * math::sqrt(q)) / kPi;
}
/// An antiderivative of disc_share over the whole line (disc_share is 0 below -1 and 1 above 1).
template <class T>
HSUV_INLINE T disc_share_integral(const T& u) {
  if (value_of(u) <= -1.0) return T(0.0);
  if (value_of(u) >= 1.0) return u;
  const T q = 1.0 - u * u, r = math::sqrt(q);
  return (u * math::acos(-u) + r - q * r / 3.0) / kPi;
}
/// (1 - u^2)^(3/2) on [-1, 1] (0 outside) and its antiderivative: the lateral first moment of the
/// submerged part of a circle of unit radius is (2/3)(1 - u^2)^(3/2).
template <class T>
HSUV_INLINE T lateral(const T& u) {
  const T q = 1.0 - u * u;
  if (!(value_of(q) > 0.0)) return T(0.0);
  return q * math::sqrt(q);
}
template <class T>
HSUV_INLINE T lateral_integral(const T& u) {
  if (value_of(u) <= -1.0) return T(-3.0 * kPi / 16.0);
  if (value_of(u) >= 1.0) return T(3.0 * kPi / 16.0);
  const T q = 1.0 - u * u, r = math::sqrt(q);
  return u * q * r / 4.0 + 3.0 * u * r / 8.0 + 3.0 * math::asin(u) / 8.0;
}
}  // namespace strip

template <class T>
HSUV_INLINE ImmersionT<T> strip_immersion(const StripHull& hull, double surface, const KinematicsT<T>& k) {
  const T c = k.cos_theta, sn = k.sin_theta, w = k.omega;
  const T depth = surface - k.x0;                  // of O, > 0 below the surface
  const T depth_dot = -(k.vx * c - k.vy * sn);     // -x0_dot
  const bool horizontal = math::abs(value_of(c)) <= 1e-9;
  const double side = value_of(c) > 0.0 ? 1.0 : -1.0;  // +1: the nose is the upper end
  const T abs_c = math::abs(c);
  const int n = hull.n;
  const double h = hull.h;
  // The surface height seen by a point of the axis at s is depth - s c; a section's line-body
  // share is 1/2 + (depth - s_j c) / (|c| h), its rate the same for every section.
  const T line_rate = horizontal ? T(0.0) : T((depth_dot + depth * (sn / c) * w) / (abs_c * h));
  const T D = hull.radius * math::abs(sn);         // the section circle's reach in height [m]
  const bool line_limit = hull.line_body || value_of(D) <= 1e-9 * h;
  const T D_dot = hull.radius * (value_of(sn) >= 0.0 ? 1.0 : -1.0) * c * w;
  // u at the section ends e = 0..n (s = -L/2 + e h), circle sections only
  auto end_u = [&](int e, T& u, T& u_dot) {
    const double s = hull.station[0] - 0.5 * h + e * h;
    const T depth_s = depth - s * c;
    u = depth_s / D;
    u_dot = (depth_dot + s * sn * w - u * D_dot) / D;
  };
  ImmersionT<T> im;
  im.strip = true;
  T share_sum(0.0), moment_sum(0.0), lateral_sum(0.0), rate_sum(0.0);
  T l22(0.0), l26(0.0), l66(0.0), l22_dot(0.0), l26_dot(0.0), l66_dot(0.0);
  T u_lo(0.0), u_lo_dot(0.0), F_lo(0.0), H_lo(0.0), f_lo(0.0);
  if (!line_limit) {
    end_u(0, u_lo, u_lo_dot);
    F_lo = strip::disc_share_integral(u_lo);
    H_lo = strip::lateral_integral(u_lo);
    f_lo = strip::disc_share(u_lo);
  }
  for (int j = 0; j < n; ++j) {
    const double s_j = hull.station[j];
    T share, share_dot, centroid, lateral(0.0);
    if (line_limit) {
      if (horizontal) {
        share = T(value_of(depth) > 0.0 ? 1.0 : 0.0);
        share_dot = T(0.0);
        centroid = T(s_j);
      } else {
        share = 0.5 + (depth - s_j * c) / (abs_c * h);
        // In the crossing the end sections are not clipped at the hull's ends (the line-body
        // sigma's unclipped formula): only between sections does a share stop at 0 or 1.
        const bool top = side > 0.0 ? j == n - 1 : j == 0, bottom = side > 0.0 ? j == 0 : j == n - 1;
        share_dot = line_rate;
        if (!top && value_of(share) > 1.0) share = T(1.0), share_dot = T(0.0);
        if (!bottom && value_of(share) < 0.0) share = T(0.0), share_dot = T(0.0);
        centroid = s_j + side * (share - 1.0) * h / 2.0;  // of the wetted part of the segment
      }
    } else {
      T u_hi, u_hi_dot;
      end_u(j + 1, u_hi, u_hi_dot);
      const T F_hi = strip::disc_share_integral(u_hi), H_hi = strip::lateral_integral(u_hi);
      const T f_hi = strip::disc_share(u_hi);
      const T du = u_hi - u_lo;
      if (math::abs(value_of(du)) > 1e-5) {  // the share is the mean of disc_share over the section
        share = (F_hi - F_lo) / du;
        share_dot = ((share - f_lo) * u_lo_dot + (f_hi - share) * u_hi_dot) / du;
        lateral = (H_hi - H_lo) / du;
      } else {  // a hull near horizontal: the section's u is nearly one value
        const T u_mid = 0.5 * (u_lo + u_hi), q = 1.0 - u_mid * u_mid;
        share = strip::disc_share(u_mid);
        const T slope = value_of(q) > 0.0 ? T(2.0 * math::sqrt(q) / kPi) : T(0.0);
        share_dot = slope * 0.5 * (u_lo_dot + u_hi_dot);
        lateral = strip::lateral(u_mid);
      }
      centroid = T(s_j);
      u_lo = u_hi, u_lo_dot = u_hi_dot, F_lo = F_hi, H_lo = H_hi, f_lo = f_hi;
    }
    share_sum += share;
    moment_sum += share * centroid;
    lateral_sum += lateral;
    rate_sum += share_dot;
    l22 += hull.a22[j] * share, l26 += hull.a26[j] * share, l66 += hull.a66[j] * share;
    l22_dot += hull.a22[j] * share_dot, l26_dot += hull.a26[j] * share_dot, l66_dot += hull.a66[j] * share_dot;
  }
  im.sigma = share_sum / double(n);
  im.s_b = value_of(share_sum) > 0.0 ? T(moment_sum / share_sum) : T(0.0);
  im.arm_axial = moment_sum / double(n);
  // lateral first moment per volume of a circle: (2/3) r^3 (1 - u^2)^(3/2) / (pi r^2), on the
  // side the body y axis points down (sin theta > 0)
  im.arm_lateral = (value_of(sn) >= 0.0 ? 1.0 : -1.0) * (2.0 * hull.radius / (3.0 * kPi)) * lateral_sum / double(n);
  im.sigma_dot = rate_sum / double(n);
  im.lambda22 = l22, im.lambda26 = l26, im.lambda66 = l66;
  im.lambda22_dot = l22_dot, im.lambda26_dot = l26_dot, im.lambda66_dot = l66_dot;
  if (hull.line_body) {
    im.sigma_fin = im.sigma;
  } else if (horizontal) {
    im.sigma_fin = T(value_of(depth - hull.fin_station * c) > 0.0 ? 1.0 : 0.0);
  } else {
    const T fin = 0.5 + (depth - hull.fin_station * c) / (abs_c * 2.0 * hull.fin_half_chord);
    im.sigma_fin = math::clamp(fin, T(0.0), T(1.0));
  }
  return im;
}


/// The strip model's immersion against a moving surface (docs/model.md, Waves). Over each
/// section the surface is its tangent plane at the section's centre: height x_s + eta_j + m_j
/// (y - y_j) with eta_j, m_j = d eta/dy at y_j = y0 + s_j sin(theta). A point (s, r) of the
/// section (axial s, body-lateral r) is at height x0 + s cos - r sin and horizontal position
/// y0 + s sin + r cos, so it lies below that plane when
///   d_j(s) + r (sin + m_j cos) > 0,   d_j(s) = depth_j - (s - s_j)(cos - m_j sin),
/// depth_j = x_s + eta_j - x0 - s_j cos the centre's depth under its plane: the still-water cut
/// with the depth d_j(s) (linear in s) and the circle's reach r |sin + m_j cos| (the plane's tilt
/// turns the chord). The share is again the exact mean of disc_share over the section, so the
/// cut is exact under any plane surface; a wave's curvature over one section is what it leaves
/// out. The rates follow the motion and the surface (eta_t, and the slope's rate through
/// d2 eta/dy dt and d2 eta/dy2). The fins' share is that of their chord under the surface taken
/// linear between the chord's ends (its kinks are where the ends cross: the fin events).
template <class T, class Time>
HSUV_INLINE ImmersionT<T> sea_strip_immersion(const StripHull& hull, double x_s, const Sea& sea,
                                              const KinematicsT<T>& k, const Time& t) {
  const T c = k.cos_theta, sn = k.sin_theta, w = k.omega;
  const T x0_dot = k.vx * c - k.vy * sn, y0_dot = k.vx * sn + k.vy * c;
  const int n = hull.n;
  const double h = hull.h, R = hull.radius;
  ImmersionT<T> im;
  im.strip = true;
  T share_sum(0.0), moment_sum(0.0), lateral_sum(0.0), rate_sum(0.0);
  T l22(0.0), l26(0.0), l66(0.0), l22_dot(0.0), l26_dot(0.0), l66_dot(0.0);
  for (int j = 0; j < n; ++j) {
    const double s_j = hull.station[j];
    const T y_dot = y0_dot + s_j * c * w;
    const SurfaceT<T> at = sea.surface(T(k.y0 + s_j * sn), t);
    const T m = at.slope, m_dot = at.slope_rate + at.curvature * y_dot;
    const T depth = x_s + at.eta - k.x0 - s_j * c;
    const T depth_dot = at.rate + m * y_dot - x0_dot + s_j * sn * w;
    const T cp = c - m * sn, cp_dot = -(sn * w) - m_dot * sn - m * c * w;  // d_j falls by cp per metre of s
    const T g = sn + m * c, g_dot = c * w + m_dot * c - m * sn * w;        // the chord's tilt
    const double g_sign = value_of(g) >= 0.0 ? 1.0 : -1.0;
    const T D = R * math::abs(g);
    T share, share_dot, centroid, lateral(0.0);
    if (hull.line_body || value_of(D) <= 1e-9 * h) {
      if (math::abs(value_of(cp)) <= 1e-9) {  // the axis parallel to the local surface
        share = T(value_of(depth) > 0.0 ? 1.0 : 0.0);
        share_dot = T(0.0);
        centroid = T(s_j);
      } else {
        const double side = value_of(cp) > 0.0 ? 1.0 : -1.0;  // +1: the section's upper end at s_j + h/2
        const T abs_cp = math::abs(cp);
        share = 0.5 + depth / (abs_cp * h);
        share_dot = (depth_dot - depth * cp_dot / cp) / (abs_cp * h);
        // unclipped at the hull's ends in the crossing, as in still water
        const bool top = side > 0.0 ? j == n - 1 : j == 0, bottom = side > 0.0 ? j == 0 : j == n - 1;
        if (!top && value_of(share) > 1.0) share = T(1.0), share_dot = T(0.0);
        if (!bottom && value_of(share) < 0.0) share = T(0.0), share_dot = T(0.0);
        centroid = s_j + side * (share - 1.0) * h / 2.0;
      }
    } else {
      const T D_dot = R * g_sign * g_dot;
      const T u_lo = (depth + 0.5 * h * cp) / D, u_hi = (depth - 0.5 * h * cp) / D;
      const T u_lo_dot = (depth_dot + 0.5 * h * cp_dot - u_lo * D_dot) / D;
      const T u_hi_dot = (depth_dot - 0.5 * h * cp_dot - u_hi * D_dot) / D;
      const T du = u_hi - u_lo;
      if (math::abs(value_of(du)) > 1e-5) {
        const T F_lo = strip::disc_share_integral(u_lo), F_hi = strip::disc_share_integral(u_hi);
        const T f_lo = strip::disc_share(u_lo), f_hi = strip::disc_share(u_hi);
        share = (F_hi - F_lo) / du;
        share_dot = ((share - f_lo) * u_lo_dot + (f_hi - share) * u_hi_dot) / du;
        lateral = (strip::lateral_integral(u_hi) - strip::lateral_integral(u_lo)) / du;
      } else {
        const T u_mid = 0.5 * (u_lo + u_hi), q = 1.0 - u_mid * u_mid;
        share = strip::disc_share(u_mid);
        const T slope = value_of(q) > 0.0 ? T(2.0 * math::sqrt(q) / kPi) : T(0.0);
        share_dot = slope * 0.5 * (u_lo_dot + u_hi_dot);
        lateral = strip::lateral(u_mid);
      }
      lateral = g_sign * lateral;  // the submerged segment lies on the side the tilt puts down
      centroid = T(s_j);
    }
    share_sum += share;
    moment_sum += share * centroid;
    lateral_sum += lateral;
    rate_sum += share_dot;
    l22 += hull.a22[j] * share, l26 += hull.a26[j] * share, l66 += hull.a66[j] * share;
    l22_dot += hull.a22[j] * share_dot, l26_dot += hull.a26[j] * share_dot, l66_dot += hull.a66[j] * share_dot;
  }
  im.sigma = share_sum / double(n);
  im.s_b = value_of(share_sum) > 0.0 ? T(moment_sum / share_sum) : T(0.0);
  im.arm_axial = moment_sum / double(n);
  im.arm_lateral = (2.0 * R / (3.0 * kPi)) * lateral_sum / double(n);
  im.sigma_dot = rate_sum / double(n);
  im.lambda22 = l22, im.lambda26 = l26, im.lambda66 = l66;
  im.lambda22_dot = l22_dot, im.lambda26_dot = l26_dot, im.lambda66_dot = l66_dot;
  if (hull.line_body) {
    im.sigma_fin = im.sigma;
  } else {
    // depths of the chord's ends under the local surface
    auto depth_at = [&](double s) { return T(x_s + sea.surface(T(k.y0 + s * sn), t).eta - k.x0 - s * c); };
    const T d_a = depth_at(hull.fin_station - hull.fin_half_chord);
    const T d_b = depth_at(hull.fin_station + hull.fin_half_chord);
    const T spread = math::abs(d_a - d_b);
    if (value_of(d_a) >= 0.0 && value_of(d_b) >= 0.0) {
      im.sigma_fin = T(1.0);
    } else if (value_of(d_a) <= 0.0 && value_of(d_b) <= 0.0) {
      im.sigma_fin = T(0.0);
    } else {  // one end under: the share of the chord whose depth is positive
      im.sigma_fin = math::clamp(T((value_of(d_a) > 0.0 ? d_a : d_b) / spread), T(0.0), T(1.0));
    }
  }
  return im;
}

/// The line-body immersion in the crossing against a moving surface, and its rate: the hull's
/// line x0 + s cos(theta), y0 + s sin(theta) meets the surface x_s + eta(y, t) at the axial
/// station s* where g(s) = x0 + s cos(theta) - x_s - eta(y0 + s sin(theta), t) = 0, found by
/// Newton's method from the flat-surface station (a fixed number of iterations: the same bits on
/// every instance; the slope term is small, so the error falls far below rounding). Unclipped,
/// as crossing_immersion; sigma_dot = (sign(cos) / L) ds*/dt with ds*/dt = -(dg/dt) / (dg/ds).
template <class T, class P, class Time>
HSUV_INLINE ImmersionT<T> sea_crossing_immersion(const PlantCoefficientsT<P>& pc, const Sea& sea,
                                                 const KinematicsT<T>& k, const Time& t, T& sigma_dot) {
  const T c = k.cos_theta, sn = k.sin_theta;
  ImmersionT<T> im;
  if (math::abs(value_of(c)) <= 1e-9) {  // horizontal hull: all in or all out, as crossing_immersion
    const SurfaceT<T> at = sea.surface(k.y0, t);
    im.sigma = value_of(pc.x_s + at.eta - k.x0) > 0.0 ? T(1.0) : T(0.0);
    im.s_b = T(0.0);
    sigma_dot = T(0.0);
    return im;
  }
  T s = (pc.x_s + sea.surface(k.y0, t).eta - k.x0) / c;
  for (int i = 0; i < 4; ++i) {
    const SurfaceT<T> at = sea.surface(T(k.y0 + s * sn), t);
    s -= (k.x0 + s * c - pc.x_s - at.eta) / (c - sn * at.slope);
  }
  const SurfaceT<T> at = sea.surface(T(k.y0 + s * sn), t);
  const double side = value_of(c) > 0.0 ? 1.0 : -1.0;
  im.sigma = 0.5 + side * s / pc.L;
  im.s_b = side * (im.sigma - 1.0) * pc.L / 2.0;
  const T x0_dot = k.vx * c - k.vy * sn, y0_dot = k.vx * sn + k.vy * c;
  const T dg_dt = x0_dot - s * sn * k.omega - at.slope * (y0_dot + s * c * k.omega) - at.rate;
  sigma_dot = -side / pc.L * dg_dt / (c - sn * at.slope);
  return im;
}

/// Effective density, added masses and buoyancy at an immersion.
template <class T, class P>
HSUV_INLINE MediumT<T> medium(const PlantCoefficientsT<P>& pc, DensityMode density, const ImmersionT<T>& im) {
  MediumT<T> med;
  med.sigma = im.sigma;
  med.s_b = im.s_b;
  const P rw = pc.rho_water, ra = pc.rho_air;
  med.rho = density == DensityMode::Paper ? T(rw) : T(ra + im.sigma * (rw - ra));
  med.lambda11 = im.sigma * pc.lambda11;
  med.lambda22 = im.sigma * pc.lambda22;
  med.lambda26 = im.sigma * pc.lambda26;
  med.lambda66 = im.sigma * pc.lambda66;
  med.B = im.sigma * pc.B_w;
  med.rho_fin = med.rho;
  if (im.strip) {  // the strip model: sectional sums, the fins' own immersion
    med.strip = true;
    med.lambda22 = im.lambda22;
    med.lambda26 = im.lambda26;
    med.lambda66 = im.lambda66;
    med.rho_fin = density == DensityMode::Paper ? T(rw) : T(ra + im.sigma_fin * (rw - ra));
    med.arm_axial = im.arm_axial;
    med.arm_lateral = im.arm_lateral;
    med.lambda11_dot = im.sigma_dot * pc.lambda11;
    med.lambda22_dot = im.lambda22_dot;
    med.lambda26_dot = im.lambda26_dot;
    med.lambda66_dot = im.lambda66_dot;
  }
  return med;
}

/// Thrust of a constant or ramp profile (tables are evaluated by the double instance).
template <class T, class P>
HSUV_INLINE T thrust(const PlantCoefficientsT<P>& pc, bool ramp, const T& t) {
  return ramp ? T(pc.thrust0 + pc.thrust_rate * t) : T(pc.thrust0);
}

/// Generalised forces (F_x, F_y, M_z) without the elevator and per radian of elevator (Y_d, M_d).
template <class T>
struct ForcesT {
  T Fx, Fy, Mz, Yd, Md;
};

/// with_fx = false leaves Fx at 0 (the pitch row without yc_inertia does not read it). The fluid
/// forces see the flow relative to the water, `flow` (the body's kinematics less the water's
/// velocity, in body axes; k itself in still water); the rigid-body terms see k.
template <class T, class P>
HSUV_INLINE ForcesT<T> forces(const PlantCoefficientsT<P>& p, const ModelOptions& opt, const T& thrust_now,
                              const KinematicsT<T>& k, const KinematicsT<T>& flow, const MediumT<T>& med,
                              const T& sigma_dot, bool with_fx) {
  const double chi = opt.yc_inertia ? 1.0 : 0.0;
  const T q = 0.5 * med.rho * flow.v * flow.v;   // dynamic pressure
  const T qv = 0.5 * med.rho * flow.v;        // q * omega_bar = qv * L * omega: regular at v = 0
  const T dG = p.G - med.B;
  const T st = k.sin_theta, ct = k.cos_theta, w = k.omega;
  // buoyancy at the wetted centroid (the strip model: at each section's)
  const T M_B = med.strip ? T(-(p.B_w * (med.arm_axial * st + med.arm_lateral * ct))) : T(-med.s_b * med.B * st);
  ForcesT<T> f;
  if (opt.hydrodynamics == Hydrodynamics::Linear) {
    f.Fx = !with_fx ? T(0.0) : T(thrust_now - q * p.S * p.Cx - dG * ct + p.m * (k.vy * w + p.xc * w * w));
    f.Fy = q * p.S * p.Cy_alpha * flow.alpha + qv * p.S * p.L * p.Cy_omega * w + dG * st - p.m * k.vx * w +
           chi * p.m * p.yc * w * w;
    f.Mz = q * p.S * p.L * p.mz_alpha * flow.alpha + qv * p.S * p.L * p.L * p.mz_omega * w +
           p.G * (p.yc * ct + p.xc * st) + M_B - p.m * p.xc * k.vx * w - chi * p.m * p.yc * k.vy * w;
  } else {
    // Cross-flow (docs/model.md): v^2 sin(alpha) cos(alpha) = -v_x v_y, v^2 sin|sin| = -v_y |v_y|,
    // v^2 cos|cos| = v_x |v_x|: smooth and periodic in alpha, no angle in the forces.
    const T h = 0.5 * med.rho;
    const T potential = -(flow.vx * flow.vy), cross = -(flow.vy * math::abs(flow.vy));
    f.Fx = !with_fx ? T(0.0)
                    : T(thrust_now - h * (flow.vx * math::abs(flow.vx)) * p.S * p.Cx - dG * ct +
                        p.m * (k.vy * w + p.xc * w * w));
    f.Fy = h * potential * p.S * p.Cy_alpha + h * cross * p.cf_force + qv * p.S * p.L * p.Cy_omega * w + dG * st -
           p.m * k.vx * w + chi * p.m * p.yc * w * w;
    f.Mz = h * potential * p.S * p.L * p.mz_alpha + h * cross * p.cf_moment +
           qv * p.S * p.L * p.L * p.mz_omega * w + p.G * (p.yc * ct + p.xc * st) + M_B - p.m * p.xc * k.vx * w -
           chi * p.m * p.yc * k.vy * w;
  }
  if (opt.kappa != 0.0 && med.strip) {  // the same from the sectional added masses' rates
    f.Fx -= p.kappa * (med.lambda11_dot * flow.vx);
    f.Fy -= p.kappa * (med.lambda22_dot * flow.vy + med.lambda26_dot * w);
    f.Mz -= p.kappa * (med.lambda26_dot * flow.vy + med.lambda66_dot * w);
  } else if (opt.kappa != 0.0) {  // shed added-mass momentum (docs/model.md); sigma_dot is 0 off the crossing
    const T ks = p.kappa * sigma_dot;
    f.Fx -= ks * p.lambda11 * flow.vx;
    f.Fy -= ks * (p.lambda22 * flow.vy + p.lambda26 * w);
    f.Mz -= ks * (p.lambda26 * flow.vy + p.lambda66 * w);
  }
  const T q_fin = med.strip ? T(0.5 * med.rho_fin * flow.v * flow.v) : q;  // the elevator's water or air
  f.Yd = q_fin * p.S * p.Cy_delta;
  f.Md = q_fin * p.S * p.L * p.mz_delta;
  return f;
}
/// The same in still water.
template <class T, class P>
HSUV_INLINE ForcesT<T> forces(const PlantCoefficientsT<P>& p, const ModelOptions& opt, const T& thrust_now,
                              const KinematicsT<T>& k, const MediumT<T>& med, const T& sigma_dot, bool with_fx) {
  return forces(p, opt, thrust_now, k, k, med, sigma_dot, with_fx);
}

/// Closed-form inverse of the symmetric mass matrix [[m11, 0, e], [0, a, b], [e, b, c]]
/// (e = -m yc with yc_inertia, else 0: then it reduces to the 2x2 pitch block, D = ac - b^2).
template <class T>
struct InverseMassT {
  T i00, i01, i02, i11, i12, i22;  // symmetric
};
template <class T>
HSUV_INLINE InverseMassT<T> inverse_mass(const T& m11, const T& a, const T& b, const T& c, const T& e) {
  const T D = a * c - b * b;
  const T det = m11 * D - a * e * e;
  return {D / det, b * e / det, -a * e / det, (m11 * c - e * e) / det, -m11 * b / det, m11 * a / det};
}
/// The same without yc_inertia (e = 0): the (1,2), (1,3) entries are zeros.
template <class T>
HSUV_INLINE InverseMassT<T> pitch_inverse(const T& m11, const T& a, const T& b, const T& c) {
  const T D = a * c - b * b;
  const T det = m11 * D;
  return {D / det, T(0.0), T(0.0), m11 * c / det, -m11 * b / det, m11 * a / det};
}
/// r0 x + r1 y + r2 z in the evaluation order of Eigen's fixed-size 3x3 matrix-vector product
/// (rows 0-1 left to right; row 2 by a pairwise reduction).
template <class T>
HSUV_INLINE T dot3(const T& r0, const T& r1, const T& r2, const T& x, const T& y, const T& z) {
  return r0 * x + r1 * y + r2 * z;
}
template <class T>
HSUV_INLINE T dot3_last(const T& r0, const T& r1, const T& r2, const T& x, const T& y, const T& z) {
  return r0 * x + (r1 * y + r2 * z);
}

template <class T, class P>
HSUV_INLINE InverseMassT<T> inverse_mass_at(const PlantCoefficientsT<P>& p, const ModelOptions& opt,
                                            const MediumT<T>& med) {
  const T m11 = p.m + med.lambda11, a = p.m + med.lambda22, b = p.m * p.xc + med.lambda26;
  const T c = p.Jz + med.lambda66;
  if (!opt.yc_inertia) return pitch_inverse(m11, a, b, c);
  return inverse_mass(m11, a, b, c, T(-p.m * p.yc));
}

/// Body accelerations from the generalised forces f at a medium.
template <class T, class P>
HSUV_INLINE BodyAccelerationT<T> acceleration_of(const ForcesT<T>& f, const PlantCoefficientsT<P>& p,
                                                 const ModelOptions& opt, const MediumT<T>& med, const T& u) {
  const InverseMassT<T> v = inverse_mass_at(p, opt, med);
  BodyAccelerationT<T> out;
  out.i02 = v.i02;
  out.i12 = v.i12;
  out.i22 = v.i22;
  if (!opt.yc_inertia) {
    out.n0 = v.i00 * f.Fx;
    out.n1 = v.i11 * f.Fy + v.i12 * f.Mz + (v.i11 * f.Yd + v.i12 * f.Md) * u;
    out.n2 = v.i12 * f.Fy + v.i22 * f.Mz + (v.i12 * f.Yd + v.i22 * f.Md) * u;
  } else {
    out.n0 = dot3(v.i00, v.i01, v.i02, f.Fx, f.Fy, f.Mz) + (v.i01 * f.Yd + v.i02 * f.Md) * u;
    out.n1 = dot3(v.i01, v.i11, v.i12, f.Fx, f.Fy, f.Mz) + (v.i11 * f.Yd + v.i12 * f.Md) * u;
    out.n2 = dot3_last(v.i02, v.i12, v.i22, f.Fx, f.Fy, f.Mz) + (v.i12 * f.Yd + v.i22 * f.Md) * u;
  }
  return out;
}

/// Body accelerations at a medium (the general path: the crossing, or yc_inertia).
template <class T, class P>
HSUV_INLINE BodyAccelerationT<T> general_acceleration(const PlantCoefficientsT<P>& p, const ModelOptions& opt,
                                                      const T& thrust_now, const KinematicsT<T>& k,
                                                      const MediumT<T>& med, const T& sigma_dot, const T& u) {
  return acceleration_of(forces(p, opt, thrust_now, k, med, sigma_dot, true), p, opt, med, u);
}

/// Body accelerations in a fixed medium (water or air, without yc_inertia): a few dozen flops.
/// As forces(): the fluid's terms see `flow` (the kinematics relative to the water; k itself in
/// still water), the rigid body's terms (m v_x omega, m v_y omega, m x_c omega^2) see k.
template <class T, class P>
HSUV_INLINE BodyAccelerationT<T> fixed_acceleration(const FixedMediumT<P>& fm, Hydrodynamics hydro,
                                                    const T& thrust_now, const KinematicsT<T>& k,
                                                    const KinematicsT<T>& flow, const T& u) {
  const T v2 = flow.v * flow.v, w = k.omega;
  const T tau1 = flow.v * w, tau4 = k.vx * w;
  BodyAccelerationT<T> out;
  if (hydro == Hydrodynamics::Linear) {
    const T tau0 = v2 * flow.alpha;
    out.n0 = fm.i00 * thrust_now + fm.x_drag * v2 + fm.x_weight * k.cos_theta + fm.x_vyw * (k.vy * w) +
             fm.x_ww * (w * w);
    out.n1 = fm.vy[0] * tau0 + fm.vy[1] * tau1 + fm.vy[2] * k.sin_theta + fm.vy[3] * k.cos_theta +
             fm.vy[4] * tau4 + fm.vy_u * v2 * u;
    out.n2 = fm.w[0] * tau0 + fm.w[1] * tau1 + fm.w[2] * k.sin_theta + fm.w[3] * k.cos_theta + fm.w[4] * tau4 +
             fm.w_u * v2 * u;
  } else {
    const T tau0 = -(flow.vx * flow.vy), cross = -(flow.vy * math::abs(flow.vy));
    out.n0 = fm.i00 * thrust_now + fm.x_drag * (flow.vx * math::abs(flow.vx)) + fm.x_weight * k.cos_theta +
             fm.x_vyw * (k.vy * w) + fm.x_ww * (w * w);
    out.n1 = fm.vy[0] * tau0 + fm.vy_cf * cross + fm.vy[1] * tau1 + fm.vy[2] * k.sin_theta +
             fm.vy[3] * k.cos_theta + fm.vy[4] * tau4 + fm.vy_u * v2 * u;
    out.n2 = fm.w[0] * tau0 + fm.w_cf * cross + fm.w[1] * tau1 + fm.w[2] * k.sin_theta + fm.w[3] * k.cos_theta +
             fm.w[4] * tau4 + fm.w_u * v2 * u;
  }
  out.i02 = T(0.0);
  out.i12 = T(fm.i12);
  out.i22 = T(fm.i22);
  return out;
}
/// The same in still water.
template <class T, class P>
HSUV_INLINE BodyAccelerationT<T> fixed_acceleration(const FixedMediumT<P>& fm, Hydrodynamics hydro,
                                                    const T& thrust_now, const KinematicsT<T>& k, const T& u) {
  return fixed_acceleration(fm, hydro, thrust_now, k, k, u);
}

/// The body's kinematics relative to moving water, and the water's acceleration in body axes:
/// the water's velocity and acceleration w (x0, y0 components) rotated by theta
/// (v_x = x0' cos(theta) + y0' sin(theta), v_y = -x0' sin(theta) + y0' cos(theta)).
template <class T>
struct RelativeFlowT {
  KinematicsT<T> flow;
  T a_x, a_y;
};
template <class T>
HSUV_INLINE RelativeFlowT<T> relative_flow(const KinematicsT<T>& k, const WaterFlowT<T>& w) {
  const T c = k.cos_theta, sn = k.sin_theta;
  RelativeFlowT<T> r{k, T(0.0), T(0.0)};
  r.flow.vx = k.vx - (w.u_x0 * c + w.u_y0 * sn);
  r.flow.vy = k.vy - (-w.u_x0 * sn + w.u_y0 * c);
  r.flow.v = math::sqrt(r.flow.vx * r.flow.vx + r.flow.vy * r.flow.vy);
  r.flow.alpha = -math::atan2(r.flow.vy, r.flow.vx);
  r.a_x = w.a_x0 * c + w.a_y0 * sn;
  r.a_y = -w.a_x0 * sn + w.a_y0 * c;
  return r;
}

/// The water's acceleration's share of the body accelerations in a fixed medium (FixedMediumT's
/// x_ax, vy_ay, w_ay).
template <class T, class P>
HSUV_INLINE void add_water_acceleration(const FixedMediumT<P>& fm, const T& a_x, const T& a_y,
                                        BodyAccelerationT<T>& out) {
  out.n0 += fm.x_ax * a_x;
  out.n1 += fm.vy_ay * a_y;
  out.n2 += fm.w_ay * a_y;
}

/// The pitch row alone (the controller's model): fixed medium.
template <class T, class P>
HSUV_INLINE PitchChannelT<T> fixed_pitch_channel(const FixedMediumT<P>& fm, Hydrodynamics hydro,
                                                 const KinematicsT<T>& k) {
  const T v2 = k.v * k.v, w = k.omega;
  PitchChannelT<T> pc;
  if (hydro == Hydrodynamics::Linear) {
    pc.f3 = fm.w[0] * (v2 * k.alpha) + fm.w[1] * (k.v * w) + fm.w[2] * k.sin_theta + fm.w[3] * k.cos_theta +
            fm.w[4] * (k.vx * w);
  } else {  // the omega row of fixed_acceleration, in its order
    pc.f3 = fm.w[0] * (-(k.vx * k.vy)) + fm.w_cf * (-(k.vy * math::abs(k.vy))) + fm.w[1] * (k.v * w) +
            fm.w[2] * k.sin_theta + fm.w[3] * k.cos_theta + fm.w[4] * (k.vx * w);
  }
  pc.g3 = fm.w_u * v2;
  return pc;
}

/// The pitch row alone at a medium (general path): f3 = row 2 of M^-1 . F, g3 = row 2 . F_delta.
template <class T, class P>
HSUV_INLINE PitchChannelT<T> general_pitch_channel(const PlantCoefficientsT<P>& p, const ModelOptions& opt,
                                                   const T& thrust_now, const KinematicsT<T>& k,
                                                   const MediumT<T>& med, const T& sigma_dot) {
  const ForcesT<T> f = forces(p, opt, thrust_now, k, med, sigma_dot, opt.yc_inertia);
  const InverseMassT<T> v = inverse_mass_at(p, opt, med);
  PitchChannelT<T> pc;
  if (!opt.yc_inertia) {
    pc.f3 = v.i12 * f.Fy + v.i22 * f.Mz;
  } else {
    pc.f3 = dot3_last(v.i02, v.i12, v.i22, f.Fx, f.Fy, f.Mz);
  }
  pc.g3 = v.i12 * f.Yd + v.i22 * f.Md;
  return pc;
}

/// xb_dot from the accelerations, the inputs and the kinematics.
template <class T>
HSUV_INLINE void body_rates(BodyAccelerationT<T> a, const PlantInputT<T>& input, bool has_moment,
                            const KinematicsT<T>& k, T* xb_dot) {
  if (has_moment) {
    a.n0 += a.i02 * input.moment;
    a.n1 += a.i12 * input.moment;
    a.n2 += a.i22 * input.moment;
  }
  a.n2 += input.pitch_accel;
  xb_dot[0] = a.n0;
  xb_dot[1] = a.n1;
  xb_dot[2] = a.n2;
  xb_dot[3] = k.omega;
  xb_dot[4] = k.vx * k.cos_theta - k.vy * k.sin_theta;  // v cos(theta - alpha)
  xb_dot[5] = k.vx * k.sin_theta + k.vy * k.cos_theta;  // v sin(theta - alpha)
}

/// The fixed-medium coefficients at sigma = 1 or 0 (what fixed_acceleration reads).
FixedMediumT<double> make_fixed_medium(const PlantCoefficientsT<double>& p, DensityMode density, double sigma);

/// The body state [v_x, v_y, omega, theta, x0, y0] of the public state [v, alpha, ...]
/// (v_x = v cos(alpha), v_y = -v sin(alpha)).
template <class T>
HSUV_INLINE void body_of_public(const T* x, T* xb) {
  xb[0] = x[0] * math::cos(x[1]);
  xb[1] = -x[0] * math::sin(x[1]);
  for (int i = 2; i < 6; ++i) xb[i] = x[i];
}

/// The public state's rates from the body state's: v_dot = (v_x v_x' + v_y v_y') / v and
/// alpha_dot = -(v_x v_y' - v_y v_x') / v^2 (the chain rule through body_of_public).
template <class T>
HSUV_INLINE void public_rates(const T* xb, const T* xb_dot, T* x_dot) {
  const T v2 = xb[0] * xb[0] + xb[1] * xb[1];
  x_dot[0] = (xb[0] * xb_dot[0] + xb[1] * xb_dot[1]) / math::sqrt(v2);
  x_dot[1] = -(xb[0] * xb_dot[1] - xb[1] * xb_dot[0]) / v2;
  for (int i = 2; i < 6; ++i) x_dot[i] = xb_dot[i];
}

}  // namespace physics

/// A plant's coefficients from its parameters (validated by the caller).
PlantCoefficientsT<double> plant_coefficients(const VehicleParams& vehicle, const Environment& environment,
                                              const ModelOptions& options);

}  // namespace hsuv
