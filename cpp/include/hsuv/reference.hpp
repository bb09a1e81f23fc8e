// Pitch command and the reference model of the paper's eq. (5), corrected (docs/controllers.md,
// docs/errata.md).
#pragma once

#include <functional>
#include <limits>
#include <vector>

#include "hsuv/scalar.hpp"

namespace hsuv {

/// Second-order reference model with unity DC gain (eq. 5, corrected: erratum E12):
///   z1r_dot = z2r,   z2r_dot = -k1 z1r - k2 z2r + k1 theta_c(t),   k1 = wn^2, k2 = 2 zeta wn.
/// The paper prints A = [[0, 1], [-a1, -a2]], B = [0, a2] and simulates a1 = -1, a2 = -0.3: as
/// printed that is unstable (pole +1.16) and its DC gain is not 1. Its text says a1, a2 > 0, so
/// the paper's numbers are read as k1 = |a1| = 1, k2 = |a2| = 0.3 (wn = 1 rad/s, zeta = 0.15).
struct ReferenceModel {
  double k1 = 1.0;  ///< wn^2 [1/s^2]
  double k2 = 0.3;  ///< 2 zeta wn [1/s]

  static ReferenceModel from_wn_zeta(double wn, double zeta);
  /// The paper's (a1, a2) mapped as k1 = |a1|, k2 = |a2| (see above).
  static ReferenceModel from_paper(double a1, double a2);
  void validate() const;  ///< k1 > 0, k2 > 0 (stable), finite
};

/// The pitch command theta_c(t) [rad].
struct Command {
  enum class Kind { Sine, Step, SmoothStep, Table, Function };
  Kind kind = Kind::Sine;
  double amplitude = 5.0 * 3.14159265358979323846 / 180.0;  ///< [rad] (sine amplitude, step height)
  double frequency = 0.1;  ///< sine frequency F [Hz]: theta_c = A sin(2 pi F t)
  double offset = 0.0;     ///< added to every kind [rad]
  double t0 = 0.0;         ///< step time [s]
  double duration = 1.0;   ///< smoothed step rise time [s] (quintic 0 -> 1, C2)
  std::vector<double> times, values;    ///< table [s], [rad]; linear interpolation, held at the ends
  std::function<double(double)> function;  ///< user callable (slow path from Python)

  static Command sine(double amplitude, double frequency, double offset = 0.0);
  static Command step(double amplitude, double t0 = 0.0, double offset = 0.0);
  static Command smooth_step(double amplitude, double t0, double duration, double offset = 0.0);
  static Command table(std::vector<double> times, std::vector<double> values);
  static Command from_function(std::function<double(double)> f);

  double value(double t) const;
  /// The first table breakpoint > t (a kink of theta_c the integrators land on), or +inf.
  double next_kink(double t) const;
  void validate() const;
  /// Whether value() is the templated closed form (sine, step, smooth step).
  bool closed_form() const { return kind == Kind::Sine || kind == Kind::Step || kind == Kind::SmoothStep; }
};

/// theta_c(t) remembered for the last t asked: RK4's two midpoint stages share their time, so
/// a closed loop evaluates the command once for both.
struct CommandCache {
  double t = std::numeric_limits<double>::quiet_NaN();
  double value = 0.0;

  double at(const Command& c, double time) {
    if (!(time == t)) {
      value = c.value(time);
      t = time;
    }
    return value;
  }
};

namespace physics {
/// theta_c(t) of the closed-form kinds (Command::closed_form()), on any scalar.
template <class T>
HSUV_INLINE T command_value(const Command& c, const T& t) {
  switch (c.kind) {
    case Command::Kind::Sine: return c.offset + c.amplitude * math::sin(T(2.0 * 3.14159265358979323846 * c.frequency * t));
    case Command::Kind::Step: return c.offset + math::select(t >= c.t0, T(c.amplitude), T(0.0));
    default: {
      const T u = math::clamp(T((t - c.t0) / c.duration), T(0.0), T(1.0));
      return c.offset + c.amplitude * u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    }
  }
}
/// The reference model's acceleration z2r_dot = -k1 z1r - k2 z2r + k1 theta_c.
template <class T>
HSUV_INLINE T reference_accel(const ReferenceModel& r, const T& z1r, const T& z2r, const T& theta_c) {
  return -r.k1 * z1r - r.k2 * z2r + r.k1 * theta_c;
}
}  // namespace physics

}  // namespace hsuv
