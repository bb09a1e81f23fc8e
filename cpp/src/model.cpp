#include "hsuv/model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hsuv {

void ModelOptions::validate() const {
  detail::require_finite("ModelOptions.kappa", kappa);
  if (kappa < 0.0 || kappa > 1.0) detail::throw_invalid("ModelOptions.kappa", "in [0, 1]", kappa);
}

Kinematics Kinematics::of_body(const double* xb) {
  Kinematics k;
  k.vx = xb[0];
  k.vy = xb[1];
  k.omega = xb[2];
  k.theta = xb[3];
  k.x0 = xb[4];
  k.y0 = xb[5];
  k.v = std::hypot(k.vx, k.vy);
  k.alpha = -std::atan2(k.vy, k.vx);
  k.sin_theta = std::sin(k.theta);
  k.cos_theta = std::cos(k.theta);
  return k;
}

Model::Model(VehicleParams vehicle, Environment environment, ModelOptions options)
    : vehicle_(std::move(vehicle)), environment_(environment), options_(options) {
  vehicle_.validate();
  environment_.validate();
  options_.validate();
  G_ = vehicle_.m * environment_.g;
  B_w_ = environment_.rho_water * environment_.g * vehicle_.V;
}

// ------------------------------------------------------------------------------------------------
// Water exit

Immersion Model::immersion(double x0, double theta) const {
  const double L = vehicle_.L;
  const double c = std::cos(theta);
  const double depth = environment_.x_s - x0;  // > 0 below the surface
  Immersion im;
  if (std::abs(c) <= 1e-9) {  // horizontal hull: all in or all out (DERIVATION 5.1)
    im.sigma = depth > 0.0 ? 1.0 : 0.0;
    return im;
  }
  im.sigma = std::clamp(0.5 + depth / (L * std::abs(c)), 0.0, 1.0);
  im.s_b = (c > 0.0 ? 1.0 : -1.0) * (im.sigma - 1.0) * L / 2.0;
  return im;
}

Phase Model::regime_of(double x0, double theta) const {
  if (options_.exit_model == ExitModel::Switch) return x0 > environment_.x_s ? Phase::Air : Phase::Submerged;
  return phase_of(immersion(x0, theta).sigma);
}

Immersion Model::immersion(const Kinematics& k, Phase regime) const {
  if (regime == Phase::Submerged) return Immersion{1.0, 0.0};
  if (regime == Phase::Air || options_.exit_model == ExitModel::Switch) return Immersion{0.0, 0.0};
  const double c = k.cos_theta;
  if (std::abs(c) <= 1e-9) return immersion(k.x0, k.theta);
  Immersion im;
  im.sigma = 0.5 + (environment_.x_s - k.x0) / (vehicle_.L * std::abs(c));
  im.s_b = (c > 0.0 ? 1.0 : -1.0) * (im.sigma - 1.0) * vehicle_.L / 2.0;
  return im;
}

Medium Model::medium(const Immersion& im) const {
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

double Model::sigma_rate(const Kinematics& k, Phase regime) const {
  if (options_.exit_model == ExitModel::Switch || regime != Phase::Crossing) return 0.0;
  const double c = k.cos_theta;
  if (std::abs(c) <= 1e-9) return 0.0;
  const double x0_dot = k.vx * c - k.vy * k.sin_theta;
  const double depth = environment_.x_s - k.x0;
  return (-x0_dot + depth * (k.sin_theta / c) * k.omega) / (vehicle_.L * std::abs(c));
}

std::array<double, 3> Model::surface_heights(const double* xb) const {
  const double half = 0.5 * vehicle_.L * std::abs(std::cos(xb[3]));
  const double h = xb[4] - environment_.x_s;
  return {h + half, h, h - half};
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
// Dynamics (SPEC section 3)

BodyAcceleration Model::body_acceleration(double t, const Kinematics& k, const Medium& med,
                                          double sigma_dot) const {
  const VehicleParams& p = vehicle_;
  const double chi = options_.yc_inertia ? 1.0 : 0.0;
  const double q = 0.5 * med.rho * k.v * k.v;   // dynamic pressure
  const double qv = 0.5 * med.rho * k.v;        // q * omega_bar = qv * L * omega: regular at v = 0
  const double dG = G_ - med.B;
  const double st = k.sin_theta, ct = k.cos_theta, w = k.omega;
  const double M_B = -med.s_b * med.B * st;     // buoyancy at the wetted centroid

  // Generalised forces without the elevator (F0) and per radian of elevator (Fd).
  double Fx = p.thrust.value(t) - q * p.S * p.Cx - dG * ct + p.m * (k.vy * w + p.xc * w * w);
  double Fy = q * p.S * p.Cy_alpha * k.alpha + qv * p.S * p.L * p.Cy_omega * w + dG * st - p.m * k.vx * w +
              chi * p.m * p.yc * w * w;
  double Mz = q * p.S * p.L * p.mz_alpha * k.alpha + qv * p.S * p.L * p.L * p.mz_omega * w +
              G_ * (p.yc * ct + p.xc * st) + M_B - p.m * p.xc * k.vx * w - chi * p.m * p.yc * k.vy * w;
  if (sigma_dot != 0.0 && options_.kappa != 0.0) {  // shed added-mass momentum (SPEC section 4)
    const double ks = options_.kappa * sigma_dot;
    Fx -= ks * p.lambda11 * k.vx;
    Fy -= ks * (p.lambda22 * k.vy + p.lambda26 * w);
    Mz -= ks * (p.lambda26 * k.vy + p.lambda66 * w);
  }
  const double Yd = q * p.S * p.Cy_delta;
  const double Md = q * p.S * p.L * p.mz_delta;

  // Closed-form inverse of the symmetric mass matrix [[m11, 0, e], [0, a, b], [e, b, c]]
  // (e = -m yc with yc_inertia, else 0; then it reduces to the 2x2 pitch block with D = ac - b^2).
  const double m11 = p.m + med.lambda11;
  const double a = p.m + med.lambda22;
  const double b = p.m * p.xc + med.lambda26;
  const double c = p.Jz + med.lambda66;
  const double e = -chi * p.m * p.yc;
  const double D = a * c - b * b;
  const double det = m11 * D - a * e * e;
  BodyAcceleration out;
  Eigen::Matrix3d& inv = out.inverse_mass;
  inv << D, b * e, -a * e,
         b * e, m11 * c - e * e, -m11 * b,
         -a * e, -m11 * b, m11 * a;
  inv /= det;
  out.drift = inv * Eigen::Vector3d(Fx, Fy, Mz);
  out.control = inv.col(1) * Yd + inv.col(2) * Md;
  return out;
}

void Model::body_derivatives(double t, const double* xb, const PlantInput& input, Phase regime,
                             double* xb_dot) const {
  const Kinematics k = Kinematics::of_body(xb);
  const BodyAcceleration acc = body_acceleration(t, k, medium(immersion(k, regime)), sigma_rate(k, regime));
  Eigen::Vector3d nu_dot = acc.drift + acc.control * input.delta_e;
  if (input.moment != 0.0) nu_dot += acc.inverse_mass.col(2) * input.moment;
  nu_dot[2] += input.pitch_accel;
  xb_dot[0] = nu_dot[0];
  xb_dot[1] = nu_dot[1];
  xb_dot[2] = nu_dot[2];
  xb_dot[3] = k.omega;
  xb_dot[4] = k.vx * k.cos_theta - k.vy * k.sin_theta;  // v cos(theta - alpha)
  xb_dot[5] = k.vx * k.sin_theta + k.vy * k.cos_theta;  // v sin(theta - alpha)
}

PitchChannel Model::pitch_channel(double t, const Kinematics& k, const Immersion& im) const {
  // The controller's model: a shed-mass rate only inside the crossing.
  const Phase regime = phase_of(im.sigma);
  const BodyAcceleration acc = body_acceleration(t, k, medium(im), sigma_rate(k, regime));
  return {acc.drift[2], acc.control[2]};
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
  Vector6 xb = x;
  xb[0] = x[0] * std::cos(x[1]);
  xb[1] = -x[0] * std::sin(x[1]);
  return xb;
}

Vector6 Model::to_public(const Vector6& xb) {
  Vector6 x = xb;
  x[0] = std::hypot(xb[0], xb[1]);
  x[1] = -std::atan2(xb[1], xb[0]);
  return x;
}

Vector6 Model::public_rate(const Vector6& xb, const Vector6& xb_dot) {
  const double vx = xb[0], vy = xb[1];
  const double v2 = vx * vx + vy * vy;
  Vector6 x_dot = xb_dot;
  x_dot[0] = (vx * xb_dot[0] + vy * xb_dot[1]) / std::sqrt(v2);
  x_dot[1] = -(vx * xb_dot[1] - vy * xb_dot[0]) / v2;
  return x_dot;
}

Vector6 Model::derivatives(double t, const Vector6& x, double delta_e) const {
  require_public_state(x);
  detail::require_finite("delta_e", delta_e);
  const Vector6 xb = to_body(x);
  Vector6 xb_dot;
  PlantInput input;
  input.delta_e = delta_e;
  body_derivatives(t, xb.data(), input, regime_of(x), xb_dot.data());
  return public_rate(xb, xb_dot);
}

std::pair<Vector6, Vector6> Model::affine(double t, const Vector6& x) const {
  require_public_state(x);
  const Vector6 xb = to_body(x);
  const Kinematics k = Kinematics::of_body(xb.data());
  const Phase regime = regime_of(x);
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
  const double dG = G_ - med.B;
  Vector5 k;
  k << p.m * (med.lambda26 - med.lambda22 * p.xc) / D,
       0.5 * med.rho * p.S * (b * p.Cy_alpha - a * p.L * p.mz_alpha) / D,
       0.5 * med.rho * p.S * p.L * (b * p.Cy_omega - a * p.L * p.mz_omega) / D,
       (a * (G_ * p.xc - med.s_b * med.B) - b * dG) / D,
       a * G_ * p.yc / D;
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
  if (options_.exit_model == ExitModel::Switch) return regime_of(x) == Phase::Air ? 0.0 : 1.0;
  return immersion(x[4], x[3]).sigma;
}

}  // namespace hsuv
