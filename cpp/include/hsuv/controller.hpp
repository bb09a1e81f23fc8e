// The one interface every elevator law implements, closed-loop or open-loop (docs/controllers.md).
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "hsuv/model.hpp"
#include "hsuv/reference.hpp"

namespace hsuv {

/// What a controller measures and knows at one instant. The full state is measured (the paper
/// assumes full-state feedback); `regime` is the plant's (the known medium: submerged, crossing, air), `in_air` the
/// same as a flag.
struct ControlInput {
  double t = 0.0;
  Vector6 x = Vector6::Zero();  ///< measured public state [v, alpha, omega, theta, x0, y0]
  Kinematics kin{};             ///< the same state's trigonometric terms (computed once)
  Regime regime = Regime::Submerged;
  bool in_air = false;
  double theta_c = 0.0;         ///< command [rad]
  double z1r = 0.0, z2r = 0.0;  ///< reference-model states [rad], [rad/s]
  double z2r_dot = 0.0;         ///< reference-model acceleration [rad/s^2]

  /// The input at (t, X) of a closed loop's state X = [body state (6), z1r, z2r, ...] in
  /// `regime`, with the command theta_c = command_at(t) (the single run's and the lanes kernel's
  /// closed loop).
  template <class CommandAt>
  void set(double time, const double* X, Regime r, CommandAt&& command_at, const ReferenceModel& reference) {
    t = time;
    kin = Kinematics::of_body(X);
    x[0] = kin.v;
    x[1] = kin.alpha;
    for (int i = 2; i < 6; ++i) x[i] = X[i];
    regime = r;
    in_air = r == Regime::Air;
    theta_c = command_at(time);
    z1r = X[6];
    z2r = X[7];
    z2r_dot = physics::reference_accel(reference, z1r, z2r, theta_c);
  }
};

/// A controller's answer: the commanded elevator before the actuator (saturation, rate limit,
/// lag) and the diagnostics the log records.
/// `s` and `lyapunov` are NaN for a law that does not define them (Controller::diagnostics()
/// says which it defines): the log then says "not defined" instead of a fake 0.
struct ControlOutput {
  double delta_cmd = 0.0;  ///< [rad]
  double s = std::numeric_limits<double>::quiet_NaN();         ///< sliding variable s = c e1 + e2
  double lyapunov = std::numeric_limits<double>::quiet_NaN();  ///< the law's Lyapunov function
};

/// Which of the ControlOutput diagnostics a law defines (the log columns s and V). A column a
/// law does not define is NaN by design and is left out of the non-finite check of a run.
struct Diagnostics {
  bool s = false;
  bool lyapunov = false;
};

/// Interface of all control laws. A controller keeps no mutable state of its own: its dynamic
/// states (adaptive estimates, integrators) live in the simulator's state vector, so one
/// controller object serves many runs on many threads at once.
class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  /// Number of dynamic states (phihat: 1 or 5; PID: 1 integrator).
  virtual int num_states() const { return 0; }
  virtual std::vector<std::string> state_names() const { return {}; }
  virtual void initial_states(double* /*xc*/) const {}
  /// The diagnostics evaluate() fills in (default: none). Read after a run.
  virtual Diagnostics diagnostics() const { return {}; }
  /// Computes the command and, when xc_dot is not null, the derivative of the controller
  /// states. Must be thread-safe (const, no shared mutable state).
  virtual ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const = 0;
  /// The first time > t at which the command has a known kink (a table breakpoint), or +inf:
  /// the integrators land there instead of stepping across it.
  virtual double next_kink(double /*t*/) const { return std::numeric_limits<double>::infinity(); }
};

/// Open-loop elevator: a constant, a table (t_i, delta_i) with linear interpolation and the
/// end values held, or a callable (t, x) -> delta_e (the slow path when it is a Python function).
class ElevatorSchedule final : public Controller {
 public:
  static ElevatorSchedule constant(double delta_e);
  static ElevatorSchedule table(std::vector<double> times, std::vector<double> values);
  static ElevatorSchedule function(std::function<double(double, const Vector6&)> f);

  std::string name() const override { return "open_loop"; }
  ControlOutput evaluate(const ControlInput& in, const double* xc, double* xc_dot) const override;
  double value(double t, const Vector6& x) const;
  double next_kink(double t) const override;

 private:
  double constant_ = 0.0;
  std::vector<double> times_, values_;
  std::function<double(double, const Vector6&)> function_;
};

}  // namespace hsuv
