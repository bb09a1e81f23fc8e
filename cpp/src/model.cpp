#include "hsuv/model.hpp"

#include "hsuv/fields.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hsuv {

void ModelOptions::validate() const {
  check_fields(*this);
  if (strip_sections > 4096) detail::throw_invalid("ModelOptions.strip_sections", "<= 4096", strip_sections);
}

PlantCoefficients plant_coefficients(const VehicleParams& v, const Environment& e, const ModelOptions& o) {
  PlantCoefficients c{};
  c.m = v.m;
  c.L = v.L;
  c.S = v.S;
  c.Jz = v.Jz;
  c.xc = v.xc;
  c.yc = v.yc;
  c.lambda11 = v.lambda11;
  c.lambda22 = v.lambda22;
  c.lambda26 = v.lambda26;
  c.lambda66 = v.lambda66;
  c.Cx = v.Cx;
  c.Cy_alpha = v.Cy_alpha;
  c.Cy_delta = v.Cy_delta;
  c.Cy_omega = v.Cy_omega;
  c.mz_alpha = v.mz_alpha;
  c.mz_delta = v.mz_delta;
  c.mz_omega = v.mz_omega;
  c.cf_force = v.eta * v.Cdc * v.Sp;
  c.cf_moment = c.cf_force * v.xp;
  c.thrust0 = v.thrust.T0;
  c.thrust_rate = v.thrust.kind == Thrust::Kind::Ramp ? v.thrust.rate : 0.0;
  c.rho_water = e.rho_water;
  c.rho_air = e.rho_air;
  c.x_s = e.x_s;
  c.kappa = o.kappa;
  c.G = v.m * e.g;
  c.B_w = e.rho_water * e.g * v.V;
  c.displaced_mass = e.rho_water * v.V;
  c.m_xc = v.m * v.xc;
  c.wet = physics::make_fixed_medium(c, o.density, 1.0);
  c.dry = physics::make_fixed_medium(c, o.density, 0.0);
  return c;
}

namespace {
/// The strip model's sections (docs/model.md, Strip theory). Each carries V/N of the volume.
/// Sectional added masses: the slender-body value of a circular section, rho pi r^2 per unit
/// length (uniform along this cylinder), times the quadratic weight c0 + c1 s + c2 s^2 that
/// makes the three fully wetted sums exactly lambda22, lambda26 (first moment) and lambda66
/// (second moment). The line-body limit gives every section 1/N of each instead.
StripHull make_strip_hull(const VehicleParams& v, const ModelOptions& o) {
  StripHull hull;
  const int n = o.strip_sections;
  hull.n = n;
  hull.h = v.L / n;
  hull.line_body = o.strip_line_body;
  hull.radius = o.strip_line_body ? 0.0 : 0.5 * v.d;
  hull.fin_station = v.fin_station;
  hull.fin_half_chord = 0.5 * v.fin_chord;
  hull.station.resize(n);
  for (int j = 0; j < n; ++j) hull.station[j] = -0.5 * v.L + (j + 0.5) * hull.h;
  hull.a22.assign(n, v.lambda22 / n);
  hull.a26.assign(n, v.lambda26 / n);
  hull.a66.assign(n, v.lambda66 / n);
  if (o.strip_line_body) return hull;
  if (std::abs(v.fin_station) + 0.5 * v.fin_chord > 0.5 * v.L * (1.0 + 1e-12))
    detail::throw_invalid("VehicleParams.fin_station",
                          "such that the fins' chord lies on the hull, |fin_station| + fin_chord/2 <= L/2 (strip model)",
                          v.fin_station);
  if (n < 3) detail::throw_invalid("ModelOptions.strip_sections", ">= 3 (three sums to match)", n);
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  for (int j = 0; j < n; ++j) {
    const double s = hull.station[j], p[5] = {1.0, s, s * s, s * s * s, s * s * s * s};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) A(r, c) += p[r + c];
  }
  const Eigen::Vector3d w = A.fullPivLu().solve(Eigen::Vector3d(v.lambda22, v.lambda26, v.lambda66));
  for (int j = 0; j < n; ++j) {
    const double s = hull.station[j], m = w[0] + w[1] * s + w[2] * s * s;
    if (!(m > 0.0))
      detail::throw_invalid("VehicleParams.lambda66",
                            "such that the strip model's sectional added mass is positive along the hull "
                            "(lambda66 / lambda22 near L^2/12, the uniform slender body's)",
                            v.lambda66);
    hull.a22[j] = m;
    hull.a26[j] = m * s;
    hull.a66[j] = m * s * s;
  }
  return hull;
}
}  // namespace

Model::Model(VehicleParams vehicle, Environment environment, ModelOptions options)
    : vehicle_(std::move(vehicle)), environment_(environment), options_(options) {
  vehicle_.validate();
  environment_.validate();
  options_.validate();
  coef_ = plant_coefficients(vehicle_, environment_, options_);
  if (options_.exit_model == ExitModel::Strip) strip_ = make_strip_hull(vehicle_, options_);
  sea_ = Sea(environment_.sea, environment_.g);
}

FixedMediumT<double> physics::make_fixed_medium(const PlantCoefficients& p, DensityMode density, double sigma) {
  // Collects the coefficients of forces() (with s_b = 0, sigma_dot = 0, chi = 0) times the rows
  // of pitch_inverse(): F_y = qS(Cy_a alpha + Cy_d delta) + qv S L Cy_w omega + dG sin - m v_x omega,
  // M_z = qSL(mz_a alpha + mz_d delta) + qv S L^2 mz_w omega + G (yc cos + xc sin) - m xc v_x omega,
  // F_x = T - qS Cx - dG cos + m (v_y omega + xc omega^2), with q = rho v^2 / 2, qv = rho v / 2.
  const Medium med = medium(p, density, Immersion{sigma, 0.0});
  const InverseMassT<double> v =
      pitch_inverse(p.m + med.lambda11, p.m + med.lambda22, p.m * p.xc + med.lambda26, p.Jz + med.lambda66);
  const double h = 0.5 * med.rho, dG = p.G - med.B;
  // Per row (i_y, i_m) = (i11, i12) for v_y_dot or (i12, i22) for omega_dot.
  auto row = [&](double iy, double im, double* out, double& out_u) {
    out[0] = h * p.S * (iy * p.Cy_alpha + im * p.L * p.mz_alpha);
    out[1] = h * p.S * p.L * (iy * p.Cy_omega + im * p.L * p.mz_omega);
    out[2] = iy * dG + im * p.G * p.xc;
    out[3] = im * p.G * p.yc;
    out[4] = -p.m * (iy + im * p.xc);
    out_u = h * p.S * (iy * p.Cy_delta + im * p.L * p.mz_delta);
  };
  // The cross-flow drag's coefficients of -v_y |v_y| (read with Hydrodynamics::CrossFlow only).
  auto cross_flow = [&](double iy, double im) { return h * (iy * p.cf_force + im * p.cf_moment); };
  FixedMediumT<double> f{};
  f.i00 = v.i00;
  f.i12 = v.i12;
  f.i22 = v.i22;
  f.x_drag = -v.i00 * h * p.S * p.Cx;
  f.x_weight = -v.i00 * dG;
  f.x_vyw = v.i00 * p.m;
  f.x_ww = v.i00 * p.m * p.xc;
  row(v.i11, v.i12, f.vy, f.vy_u);
  row(v.i12, v.i22, f.w, f.w_u);
  f.vy_cf = cross_flow(v.i11, v.i12);
  f.w_cf = cross_flow(v.i12, v.i22);
  // The water's acceleration (a_x, a_y) in a sea: F_x += (rho V sigma + lambda11) a_x,
  // F_y += (rho V sigma + lambda22) a_y, M_z += (lambda26 + rho V sigma s_b) a_y.
  const double fk = sigma * p.displaced_mass;
  f.x_ax = v.i00 * (fk + med.lambda11);
  f.vy_ay = v.i11 * (fk + med.lambda22) + v.i12 * (med.lambda26 + fk * med.s_b);
  f.w_ay = v.i12 * (fk + med.lambda22) + v.i22 * (med.lambda26 + fk * med.s_b);
  f.rho_ratio = med.rho / p.rho_water;
  return f;
}

// ------------------------------------------------------------------------------------------------
// Water exit

Immersion Model::immersion(double x0, double theta) const {
  if (options_.exit_model == ExitModel::Strip) {  // the sections' immersion at rest, clipped
    double xb[6] = {0.0, 0.0, 0.0, theta, x0, 0.0};
    const Regime regime = regime_of(x0, theta);
    Immersion im = immersion(Kinematics::of_body(xb), regime);
    if (regime == Regime::Air) im.sigma_fin = 0.0;
    im.sigma = std::clamp(im.sigma, 0.0, 1.0);
    im.sigma_fin = std::clamp(im.sigma_fin, 0.0, 1.0);
    return im;
  }
  const double L = vehicle_.L;
  const double c = math::cos(theta);
  const double depth = environment_.x_s - x0;  // > 0 below the surface
  Immersion im;
  if (std::abs(c) <= 1e-9) {  // horizontal hull: all in or all out (sigma undefined)
    im.sigma = depth > 0.0 ? 1.0 : 0.0;
    return im;
  }
  im.sigma = std::clamp(0.5 + depth / (L * std::abs(c)), 0.0, 1.0);
  im.s_b = (c > 0.0 ? 1.0 : -1.0) * (im.sigma - 1.0) * L / 2.0;
  im.sigma_fin = im.sigma;
  return im;
}

Regime Model::regime_of(double x0, double theta) const {
  if (options_.exit_model == ExitModel::Switch) return x0 > environment_.x_s ? Regime::Air : Regime::Submerged;
  if (options_.exit_model == ExitModel::Strip) {  // from the event heights (the fins lie within)
    const double xb[6] = {0.0, 0.0, 0.0, theta, x0, 0.0};
    const auto h = surface_heights(xb);
    return h[0] <= 0.0 ? Regime::Submerged : (h[2] >= 0.0 ? Regime::Air : Regime::Crossing);
  }
  return regime_of(immersion(x0, theta).sigma);
}

std::array<double, 3> Model::surface_heights(const double* xb) const {
  double half = physics::hull_half_extent(vehicle_.L, math::cos(xb[3]));
  if (strip_.radius > 0.0) half += strip_.radius * std::abs(math::sin(xb[3]));  // the end's rim
  const double h = xb[4] - environment_.x_s;
  return {h + half, h, h - half};
}

std::array<double, 2> Model::fin_heights(const double* xb) const {
  const double c = math::cos(xb[3]);
  const double centre = xb[4] - environment_.x_s + vehicle_.fin_station * c;
  const double half = 0.5 * vehicle_.fin_chord * std::abs(c);
  return {centre + half, centre - half};
}

std::array<double, 3> Model::surface_heights(double t, const double* xb) const {
  if (!sea_.active()) return surface_heights(xb);
  double sn, c;
  math::sincos(xb[3], sn, c);
  const double top = c >= 0.0 ? 0.5 * vehicle_.L : -0.5 * vehicle_.L;  // the end the higher one when flat
  // Far from the surface (|flat height| > max |eta|) the height's sign is known: the flat height
  // less the largest elevation, a lower bound of |height| (what the event-rate skip needs).
  // The strip model's ends are their rims: the circle's highest (lowest) point above the
  // surface's tangent plane at the end, r |sin(theta) + slope cos(theta)| (as the sections see it).
  const double r = strip_.radius;
  const double reach = sea_.max_elevation() + r * sea_.max_slope() * std::abs(c);
  auto height = [&](double s, double rim) {
    const double flat = xb[4] + s * c - environment_.x_s + rim * r * std::abs(sn);
    if (flat > reach) return flat - reach;
    if (flat < -reach) return flat + reach;
    const SurfaceT<double> at = sea_.surface(xb[5] + s * sn, t);
    return xb[4] + s * c - environment_.x_s - at.eta + rim * r * std::abs(sn + at.slope * c);
  };
  if (r == 0.0) {  // points of the axis
    auto axis = [&](double s) {
      const double flat = xb[4] + s * c - environment_.x_s;
      if (flat > sea_.max_elevation()) return flat - sea_.max_elevation();
      if (flat < -sea_.max_elevation()) return flat + sea_.max_elevation();
      return flat - sea_.surface(xb[5] + s * sn, t).eta;
    };
    return {axis(top), axis(0.0), axis(-top)};
  }
  return {height(top, 1.0), height(0.0, 0.0), height(-top, -1.0)};
}

std::array<double, 2> Model::fin_heights(double t, const double* xb) const {
  if (!sea_.active()) return fin_heights(xb);
  double sn, c;
  math::sincos(xb[3], sn, c);
  const double half = c >= 0.0 ? 0.5 * vehicle_.fin_chord : -0.5 * vehicle_.fin_chord;
  const double reach = sea_.max_elevation();
  auto height = [&](double s) {  // as surface_heights(t, xb): a lower bound of |height| far off
    const double flat = xb[4] + s * c - environment_.x_s;
    if (flat > reach) return flat - reach;
    if (flat < -reach) return flat + reach;
    return flat - sea_.surface(xb[5] + s * sn, t).eta;
  };
  return {height(vehicle_.fin_station + half), height(vehicle_.fin_station - half)};
}

ImmersionT<double> Model::sea_strip_immersion(double t, const Kinematics& k) const {
  return physics::sea_strip_immersion(strip_, coef_.x_s, sea_, k, t);
}

void Model::surface_event_rates(double rate_x0, double rate_theta, double rate_y0, double* R) const {
  // The heights are g_i = x0 - x_s + c_i (L/2)|cos(theta)| with c = (1, 0, -1) (and the ends'
  // rims): |dg_i/dt| <= |x0'| + |c_i| reach |theta'| along any path (|sin| <= 1).
  const double rate_ends = surface_reach() * rate_theta;
  R[0] = rate_x0 + rate_ends;
  R[1] = rate_x0;
  R[2] = rate_x0 + rate_ends;
  if (has_fin_events()) {  // fins: x0 + (fin_station cos +- chord/2 |cos|)
    const double reach = std::abs(vehicle_.fin_station) + 0.5 * vehicle_.fin_chord;
    R[3] = R[4] = rate_x0 + reach * rate_theta;
  }
  if (sea_.active()) {
    // In a sea g_i also carries -eta(y0 + s_i sin(theta), t): |d eta/dt| <= sum a omega, and
    // |d eta/dy| <= sum a k times the point's horizontal rate |y0'| + |s_i| |theta'|.
    const double half = 0.5 * vehicle_.L;
    R[0] += sea_.max_rate() + sea_.max_slope() * (rate_y0 + half * rate_theta);
    R[1] += sea_.max_rate() + sea_.max_slope() * rate_y0;
    R[2] += sea_.max_rate() + sea_.max_slope() * (rate_y0 + half * rate_theta);
    if (const double r = strip_.radius; r > 0.0) {
      // the strip model's rims r |sin(theta) + slope cos(theta)|: beyond r |theta'| (in
      // surface_reach) the slope's own rate, |d slope/dt| + |slope| |theta'|
      const double rim = r * (sea_.max_slope_rate() + sea_.max_curvature() * (rate_y0 + half * rate_theta) +
                              sea_.max_slope() * rate_theta);
      R[0] += rim;
      R[2] += rim;
    }
    if (has_fin_events()) {  // the fins' chord ends
      const double reach = std::abs(vehicle_.fin_station) + 0.5 * vehicle_.fin_chord;
      R[3] += sea_.max_rate() + sea_.max_slope() * (rate_y0 + reach * rate_theta);
      R[4] += sea_.max_rate() + sea_.max_slope() * (rate_y0 + reach * rate_theta);
    }
  }
}

Regime Model::regime_at(double t, const double* xb) const {
  if (!sea_.active()) return regime_of(xb[4], xb[3]);
  const auto h = surface_heights(t, xb);
  if (options_.exit_model == ExitModel::Switch) return h[1] > 0.0 ? Regime::Air : Regime::Submerged;
  return h[0] <= 0.0 ? Regime::Submerged : (h[2] >= 0.0 ? Regime::Air : Regime::Crossing);
}

void Model::apply_switch_jump(double* xb, bool to_air) const {
  if (options_.kappa == 0.0) return;  // the shed fluid keeps its momentum: velocities continuous
  // d nu / d sigma = -kappa M(sigma)^-1 Lambda_w nu, the short-transition limit of the smooth
  // model's -kappa sigma_dot Lambda_w nu term; integrated by RK4 in sigma (1000 steps: error
  // far below 1e-12 relative, once per crossing).
  const VehicleParams& p = vehicle_;
  Eigen::Matrix3d Lw;
  Lw << p.lambda11, 0.0, 0.0, 0.0, p.lambda22, p.lambda26, 0.0, p.lambda26, p.lambda66;
  const double chi = options_.yc_inertia ? 1.0 : 0.0;
  auto mass = [&](double s) {
    Eigen::Matrix3d M;
    M << p.m + s * p.lambda11, 0.0, -chi * p.m * p.yc,
         0.0, p.m + s * p.lambda22, p.m * p.xc + s * p.lambda26,
         -chi * p.m * p.yc, p.m * p.xc + s * p.lambda26, p.Jz + s * p.lambda66;
    return M;
  };
  auto rate = [&](double s, const Eigen::Vector3d& nu) -> Eigen::Vector3d {
    return -options_.kappa * mass(s).partialPivLu().solve(Lw * nu);
  };
  Eigen::Vector3d nu(xb[0], xb[1], xb[2]);
  const int n = 1000;
  const double h = (to_air ? -1.0 : 1.0) / n;
  double s = to_air ? 1.0 : 0.0;
  for (int i = 0; i < n; ++i, s += h) {
    const Eigen::Vector3d k1 = rate(s, nu);
    const Eigen::Vector3d k2 = rate(s + h / 2, nu + h / 2 * k1);
    const Eigen::Vector3d k3 = rate(s + h / 2, nu + h / 2 * k2);
    const Eigen::Vector3d k4 = rate(s + h, nu + h * k3);
    nu += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  xb[0] = nu[0];
  xb[1] = nu[1];
  xb[2] = nu[2];
}

// ------------------------------------------------------------------------------------------------
// Dynamics (eq. (1) corrected, docs/model.md)

BodyAcceleration Model::body_acceleration(double t, const Kinematics& k, const Medium& med,
                                          double sigma_dot) const {
  const VehicleParams& p = vehicle_;
  const physics::ForcesT<double> f = physics::forces(coef_, options_, thrust_at(t), k, med, sigma_dot, true);
  const double e = options_.yc_inertia ? -p.m * p.yc : -0.0 * p.m * p.yc;
  const physics::InverseMassT<double> v = physics::inverse_mass(
      p.m + med.lambda11, p.m + med.lambda22, p.m * p.xc + med.lambda26, p.Jz + med.lambda66, e);
  BodyAcceleration out;
  out.inverse_mass << v.i00, v.i01, v.i02, v.i01, v.i11, v.i12, v.i02, v.i12, v.i22;
  out.drift << physics::dot3(v.i00, v.i01, v.i02, f.Fx, f.Fy, f.Mz), physics::dot3(v.i01, v.i11, v.i12, f.Fx, f.Fy, f.Mz),
      physics::dot3_last(v.i02, v.i12, v.i22, f.Fx, f.Fy, f.Mz);
  out.control << v.i01 * f.Yd + v.i02 * f.Md, v.i11 * f.Yd + v.i12 * f.Md, v.i12 * f.Yd + v.i22 * f.Md;
  return out;
}

void Model::body_derivatives(double t, const double* xb, const PlantInput& input, Regime regime,
                             double* xb_dot) const {
  body_derivatives(t, Kinematics::of_body(xb), input, regime, xb_dot);
}

namespace {
/// A, B and the rates from the derivatives of six rates with respect to (the six states, delta_e).
Model::Linearization linearization_of(const AutoDiff* rates) {
  Model::Linearization out;
  for (int i = 0; i < 6; ++i) {
    const auto& d = rates[i].derivatives();
    out.x_dot[i] = rates[i].value();
    out.A.row(i) = d.template head<6>().transpose();
    out.B[i] = d[6];
  }
  return out;
}
}  // namespace

Model::Linearization Model::linearize_body(double t, const Vector6& xb, double delta_e, Regime regime) const {
  // Seven independent variables: the six body states and the elevator.
  AutoDiff x[6];
  for (int i = 0; i < 6; ++i) x[i] = AutoDiff(xb[i], kAutoDiffVariables, i);
  PlantInputT<AutoDiff> input;
  input.delta_e = AutoDiff(delta_e, kAutoDiffVariables, 6);
  AutoDiff dx[6];
  body_derivatives(AutoDiff(t), KinematicsT<AutoDiff>::of_body(x), input, regime, dx);
  return linearization_of(dx);
}

Model::Linearization Model::linearize(double t, const Vector6& x, double delta_e) const {
  // Chain rule through the change of coordinates: x -> xb -> xb_dot -> x_dot.
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(x[i])) detail::throw_invalid("x[" + std::to_string(i) + "]", "finite", x[i]);
  if (!(x[0] > 0.0)) detail::throw_invalid("x[0] (v)", "> 0: alpha is undefined at rest", x[0]);
  detail::require_finite("delta_e", delta_e);
  AutoDiff xp[6], xb[6];
  for (int i = 0; i < 6; ++i) xp[i] = AutoDiff(x[i], kAutoDiffVariables, i);
  physics::body_of_public(xp, xb);
  PlantInputT<AutoDiff> input;
  input.delta_e = AutoDiff(delta_e, kAutoDiffVariables, 6);
  AutoDiff dxb[6], dx[6];
  const Vector6 xb_value = to_body(x);
  body_derivatives(AutoDiff(t), KinematicsT<AutoDiff>::of_body(xb), input, regime_at(t, xb_value.data()), dxb);
  physics::public_rates(xb, dxb, dx);
  return linearization_of(dx);
}

// ------------------------------------------------------------------------------------------------
// The paper's state

namespace {
void require_public_state(const Vector6& x) {
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(x[i])) detail::throw_invalid("x[" + std::to_string(i) + "]", "finite", x[i]);
  if (!(x[0] > 0.0)) detail::throw_invalid("x[0] (v)", "> 0: alpha is undefined at rest", x[0]);
}
}  // namespace

Vector6 Model::to_body(const Vector6& x) {
  Vector6 xb;
  physics::body_of_public(x.data(), xb.data());
  return xb;
}

Vector6 Model::to_public(const Vector6& xb) {
  Vector6 x = xb;
  x[0] = std::sqrt(xb[0] * xb[0] + xb[1] * xb[1]);  // as KinematicsT::of_body
  x[1] = -math::atan2(xb[1], xb[0]);
  return x;
}

Vector6 Model::public_rate(const Vector6& xb, const Vector6& xb_dot) {
  Vector6 x_dot;
  physics::public_rates(xb.data(), xb_dot.data(), x_dot.data());
  return x_dot;
}

Vector6 Model::derivatives(double t, const Vector6& x, double delta_e) const {
  require_public_state(x);
  detail::require_finite("delta_e", delta_e);
  const Vector6 xb = to_body(x);
  Vector6 xb_dot;
  PlantInput input;
  input.delta_e = delta_e;
  body_derivatives(t, xb.data(), input, regime_at(t, xb.data()), xb_dot.data());
  return public_rate(xb, xb_dot);
}

std::pair<Vector6, Vector6> Model::affine(double t, const Vector6& x) const {
  require_public_state(x);
  const Vector6 xb = to_body(x);
  const Kinematics k = Kinematics::of_body(xb.data());
  const Regime regime = regime_of(x);
  const BodyAcceleration acc = body_acceleration(t, k, medium(immersion(k, regime)), sigma_rate(k, regime));
  Vector6 fb, gb = Vector6::Zero();
  fb << acc.drift, k.omega, k.vx * k.cos_theta - k.vy * k.sin_theta, k.vx * k.sin_theta + k.vy * k.cos_theta;
  gb.head<3>() = acc.control;
  Vector6 f = public_rate(xb, fb);
  // g is the linear part: the public-rate map is linear in the body rate.
  Vector6 g = public_rate(xb, gb);
  g.tail<3>().setZero();
  return {f, g};
}

PitchChannel Model::f3_g3(double t, const Vector6& x) const {
  require_public_state(x);
  const Vector6 xb = to_body(x);
  const Kinematics k = Kinematics::of_body(xb.data());
  return pitch_channel(t, k, immersion(k, regime_of(x)));
}

Vector5 Model::regressor(const Kinematics& k) {
  Vector5 d;
  d << k.vx * k.omega, -k.v * k.v * k.alpha, -k.v * k.omega, k.sin_theta, k.cos_theta;
  return d;
}

Vector5 Model::regressor(const Vector6& x) {
  const Vector6 xb = to_body(x);
  return regressor(Kinematics::of_body(xb.data()));
}

Vector5 Model::k3(const Medium& med) const {
  const VehicleParams& p = vehicle_;
  const double a = p.m + med.lambda22, b = p.m * p.xc + med.lambda26, c = p.Jz + med.lambda66;
  const double D = a * c - b * b;
  const double dG = coef_.G - med.B;
  Vector5 k;
  k << p.m * (med.lambda26 - med.lambda22 * p.xc) / D,
       0.5 * med.rho * p.S * (b * p.Cy_alpha - a * p.L * p.mz_alpha) / D,
       0.5 * med.rho * p.S * p.L * (b * p.Cy_omega - a * p.L * p.mz_omega) / D,
       (a * (coef_.G * p.xc - med.s_b * med.B) - b * dG) / D,
       a * coef_.G * p.yc / D;
  if (med.strip) {  // the buoyancy arms of the sections: M_B = -B_w (arm_axial sin + arm_lateral cos)
    k[3] = (a * (coef_.G * p.xc - coef_.B_w * med.arm_axial) - b * dG) / D;
    k[4] = a * (coef_.G * p.yc - coef_.B_w * med.arm_lateral) / D;
  }
  return k;
}

Vector5 Model::k3(const Vector6& x) const {
  require_public_state(x);
  const Vector6 xb = to_body(x);
  const Kinematics k = Kinematics::of_body(xb.data());
  return k3(medium(immersion(k, regime_of(x))));
}

double Model::wetted_fraction(const Vector6& x) const {
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(x[i])) detail::throw_invalid("x[" + std::to_string(i) + "]", "finite", x[i]);
  if (options_.exit_model == ExitModel::Switch) return regime_of(x) == Regime::Air ? 0.0 : 1.0;
  return immersion(x[4], x[3]).sigma;
}

}  // namespace hsuv
