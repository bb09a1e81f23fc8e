// A moving free surface: linear (Airy) waves travelling along +y0 or -y0 (docs/model.md, "Waves").
//
// SeaState describes the sea (the [sea] table of a scenario file); Sea is its evaluation: a sum
// of linear wave components formed once, then the surface elevation eta(y0, t), its slope and
// rate, and the orbital velocity and acceleration of the water, templated on the scalar like the
// plant (plant.hpp). x0 is height (up), y0 horizontal; the still surface is x0 = x_s.
//
// Component i: eta_i = a_i cos(psi_i), psi_i = k_i y0 - omega_i (t + t_0) + phi_i, with the
// dispersion relation omega^2 = g k tanh(k h) (signed k_i: the direction of travel). Below the
// surface the water moves with the potential flow of linear theory,
//   u_y = a omega C(z) cos(psi),  u_z = a omega S(z) sin(psi)   (z = x0 - x_s, up),
//   C(z) = cosh(k (z + h)) / sinh(k h),  S(z) = sinh(k (z + h)) / sinh(k h)   (-> e^{kz} deep),
// its local accelerations are the time derivatives; above the surface the velocity is zero.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "hsuv/scalar.hpp"

namespace hsuv {

/// The sea a run meets. Kind none (the default) is the still surface.
struct SeaState {
  enum class Kind : int {
    None = 0,               ///< still water: the surface is the plane x0 = x_s
    Regular = 1,            ///< one Airy wave: height (crest to trough), period, phase
    Jonswap = 2,            ///< irregular: JONSWAP spectrum of Hs = height, Tp = period, gamma
    PiersonMoskowitz = 3,   ///< irregular: Pierson-Moskowitz spectrum (JONSWAP with gamma = 1)
  };
  Kind kind = Kind::None;
  double height = 0.0;     ///< regular: wave height H; irregular: significant height Hs = 4 sqrt(m0) [m]
  double period = 8.0;     ///< regular: wave period T; irregular: peak period Tp [s]
  double gamma = 3.3;      ///< JONSWAP peak enhancement [-] (1 is Pierson-Moskowitz)
  int components = 200;    ///< number of wave components of an irregular sea
  int seed = 1;            ///< seed of the random phases (and frequencies within their bins)
  double direction = 1.0;  ///< direction of travel: +1 towards +y0, -1 towards -y0
  double phase = 0.0;      ///< phase added to every component [rad] (regular: crest at y0 = 0, t = 0 for 0)
  double time_offset = 0.0;  ///< the sea's clock at t = 0 [s] (the launch time within the waves)
  double depth = std::numeric_limits<double>::infinity();  ///< water depth [m]; inf = deep water

  /// True when the sea moves (a kind other than none and a height > 0).
  bool active() const { return kind != Kind::None && height > 0.0; }
  void validate() const;
};

/// The WMO sea-state code's significant height and a typical peak period (open-ocean North
/// Atlantic statistics: the mean Hs of the code's band and its most probable modal period), for
/// codes 2 to 8; false for other codes (0 and 1 are calm to rippled: no sea to speak of).
bool sea_state_code(int code, double& hs, double& tp);

/// The wave number of angular frequency omega [rad/s] in water of depth h (inf: deep), from the
/// dispersion relation omega^2 = g k tanh(k h), solved by Newton's method to machine precision.
double wave_number(double omega, double g, double depth);

/// The JONSWAP spectral density S(omega) [m^2 s / rad] of significant height hs and peak period
/// tp (gamma = 1: Pierson-Moskowitz), normalised so that 4 sqrt(integral S) = hs over (0, inf).
double jonswap_density(double omega, double hs, double tp, double gamma);

/// The water's motion at a point: velocity and local acceleration, x0 (up) and y0 components.
template <class T>
struct WaterFlowT {
  T u_x0 = T(0.0), u_y0 = T(0.0);
  T a_x0 = T(0.0), a_y0 = T(0.0);
};

/// The surface at a horizontal position: elevation above x_s and its derivatives.
template <class T>
struct SurfaceT {
  T eta = T(0.0);    ///< elevation above the still level [m]
  T slope = T(0.0);  ///< d eta / d y0 [-]
  T rate = T(0.0);   ///< d eta / d t [m/s]
  T curvature = T(0.0);   ///< d2 eta / d y0^2 [1/m]
  T slope_rate = T(0.0);  ///< d2 eta / d y0 dt [1/s] (the strip sections' rates read these two)
};

namespace detail {
// std:: for double, Eigen's (found by argument-dependent lookup) for AutoDiff.
template <class T>
HSUV_INLINE T sea_exp(const T& x) {
  using std::exp;
  return exp(x);
}
}  // namespace detail

/// A sea's components, formed once from a SeaState (no allocation while evaluating).
class Sea {
 public:
  Sea() = default;
  /// Validates the state; g is the gravity of the environment [m/s^2].
  Sea(const SeaState& state, double g);

  /// False for still water (no components): the plant then takes its flat-surface paths.
  bool active() const { return !amplitude_.empty(); }
  const SeaState& state() const { return state_; }
  int size() const { return static_cast<int>(amplitude_.size()); }
  const std::vector<double>& amplitudes() const { return amplitude_; }
  const std::vector<double>& frequencies() const { return omega_; }
  const std::vector<double>& wave_numbers() const { return k_; }  ///< signed: the direction of travel
  const std::vector<double>& phases() const { return phi_; }
  /// Bounds over all y0, t: |d eta / d y0| <= max_slope(), |d eta / d t| <= max_rate()
  /// (the event-rate bounds of the surface events).
  double max_slope() const { return max_slope_; }
  double max_rate() const { return max_rate_; }
  /// |eta| <= max_elevation() = sum of the amplitudes.
  double max_elevation() const { return max_elevation_; }
  /// Bounds over all y0, t of |d2 eta / dy0 dt| and |d2 eta / dy0^2| (the strip model's rims
  /// carry the slope's rate).
  double max_slope_rate() const { return max_slope_rate_; }
  double max_curvature() const { return max_curvature_; }

  /// The surface at (y0, t).
  template <class T, class Time>
  SurfaceT<T> surface(const T& y0, const Time& t) const {
    SurfaceT<T> s;
    const Time ts = t + state_.time_offset;
    for (std::size_t i = 0; i < amplitude_.size(); ++i) {
      T sn, cs;
      math::sincos(T(k_[i] * y0 - omega_[i] * ts + phi_[i]), sn, cs);
      s.eta += amplitude_[i] * cs;
      s.slope -= amplitude_[i] * k_[i] * sn;
      s.rate += amplitude_[i] * omega_[i] * sn;
      s.curvature -= amplitude_[i] * k_[i] * k_[i] * cs;
      s.slope_rate += amplitude_[i] * k_[i] * omega_[i] * cs;
    }
    return s;
  }

  /// The water's velocity and acceleration at height z above x_s (the still level) and y0 at t:
  /// zero above the local surface; under a crest (0 < z <= eta) the field at z = 0.
  /// Below -max_elevation() the point is in the water whatever the waves; the components are
  /// summed in increasing |k| and stop where e^{|k| z} < e^-30 (~1e-13 of their surface motion;
  /// in deep enough water for the decay to hold, |k| h > 1).
  template <class T, class Time>
  WaterFlowT<T> flow(const T& z, const T& y0, const Time& t) const {
    WaterFlowT<T> w;
    const T zc = z < 0.0 ? T(z) : T(0.0);
    const Time ts = t + state_.time_offset;
    const bool deep = std::isinf(state_.depth);
    const bool surely_wet = value_of(z) < -max_elevation_;
    T eta = T(0.0);
    for (std::size_t i = 0; i < amplitude_.size(); ++i) {
      const double ka = std::abs(k_[i]), om = omega_[i], a = amplitude_[i];
      if (surely_wet && ka * value_of(zc) < -30.0 && ka * state_.depth > 1.0) break;
      T sn, cs;
      math::sincos(T(k_[i] * y0 - om * ts + phi_[i]), sn, cs);
      eta += a * cs;
      // C = cosh(k(z+h))/sinh(kh), S = sinh(k(z+h))/sinh(kh) in exponentials (no overflow).
      const T up = detail::sea_exp(T(ka * zc));
      T C = up, S = up;
      if (!deep) {
        const T down = detail::sea_exp(T(-ka * (zc + 2.0 * state_.depth)));
        const double denominator = 1.0 - std::exp(-2.0 * ka * state_.depth);
        C = (up + down) / denominator;
        S = (up - down) / denominator;
      }
      const double sign = k_[i] < 0.0 ? -1.0 : 1.0;  // horizontal velocity along the travel
      w.u_y0 += sign * a * om * C * cs;
      w.u_x0 += a * om * S * sn;
      w.a_y0 += sign * a * om * om * C * sn;
      w.a_x0 -= a * om * om * S * cs;
    }
    if (!surely_wet && !(z <= eta)) return WaterFlowT<T>{};  // in the air
    return w;
  }

 private:
  SeaState state_{};
  std::vector<double> amplitude_, omega_, k_, phi_;
  double max_slope_ = 0.0, max_rate_ = 0.0, max_elevation_ = 0.0, max_slope_rate_ = 0.0, max_curvature_ = 0.0;
};

}  // namespace hsuv
