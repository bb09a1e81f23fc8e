// hsuv/integrators.hpp -- header-only ODE integrators (docs/integrators.md).
//
//   * Rk4     : classic fourth-order Runge-Kutta, fixed step, 3rd-order continuous extension.
//   * Dopri5  : Dormand-Prince 5(4), FSAL, PI step-size control, 4th-order dense output.
//   * Dop853  : Dormand-Prince 8(5,3), FSAL, Hairer's DOP853 error estimate and step-size
//               control, 7th-order dense output (three more stages, evaluated on demand).
//   * integrate() / solve(): the driver, with events g(t, x) = 0 (direction, Continue / Restart /
//     Stop), breakpoints (sample instants the stepper must land on) and a zero-order-hold hook.
//
// References
//   [HNW] E. Hairer, S. P. Norsett, G. Wanner, Solving Ordinary Differential Equations I,
//         Nonstiff Problems, 2nd ed., Springer 1993: II.1 (RK4), II.4 (error norm, starting step),
//         II.5 (DOPRI5 tableau, Table 5.2), II.6 (dense output), and the Fortran code DOPRI5
//         (PI control, Section IV.2 of vol. II, "stabilized step size control"); II.5 (the
//         8(5,3) pair, its error estimate) and II.6 (its 7th-order dense output) as in the
//         Fortran code DOP853 (Hairer and Wanner, 1993 and later).
//   [PD]  P. J. Prince, J. R. Dormand, High order embedded Runge-Kutta formulae, J. Comput.
//         Appl. Math. 7 (1981) 67-75 -- the 8th-order coefficients of DOP853.
//   [Sha] L. F. Shampine, Some practical Runge-Kutta formulas, Math. Comp. 46 (1986) -- the
//         continuous extension used by DOPRI5's CONTD5 and by scipy's RK45 (its matrix P).
//
// Design notes
//   * Systems are template parameters (no virtual calls); see SystemBase for the concept.
//   * StateVector has a fixed maximum capacity (kMaxStateDim), so nothing in a step -- nor in
//     the whole integrate() loop -- touches the heap.
//   * Only forward integration (t_end >= t0) is supported here; the generic Python solver
//     integrates backwards by reversing time (s = -t) around it.
//   * A discontinuous right-hand side (e.g. switching control sign(s)) ruins any adaptive
//     method's error estimate and order: the step size collapses at the switching surface.
//     The remedies are a boundary layer (sat(s/phi) instead of sign(s)), an event on s = 0 with
//     Restart (the stepper then never integrates across the discontinuity), or the fixed-step
//     Rk4 with the input held over each step (zero-order hold).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

// Unrolls the loop that follows by n (GCC, Clang); nothing elsewhere.
#if defined(__clang__)
#define HSUV_UNROLL(n) _Pragma("unroll")
#elif defined(__GNUC__)
#define HSUV_PRAGMA(x) _Pragma(#x)
#define HSUV_UNROLL(n) HSUV_PRAGMA(GCC unroll n)
#else
#define HSUV_UNROLL(n)
#endif

namespace hsuv {

inline constexpr int kMaxStateDim = 24;  ///< fixed maximum state size: no heap allocation ever
inline constexpr int kMaxEvents = 16;    ///< maximum number of event functions of a system

/// State vector: dynamic size up to kMaxStateDim, storage inline (never on the heap).
using StateVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxStateDim, 1>;

/// What the integration does after System::on_event returns.
enum class EventAction {
  Continue,  ///< just record; the step is not cut, integration goes on
  Restart,   ///< cut the step at the event, take the (possibly jumped) state, restart there
  Stop       ///< terminal event: integration ends at the event time
};

enum class IntegrationStatus {
  Success,           ///< reached t_end
  TerminalEvent,     ///< an event returned EventAction::Stop
  StoppedBySystem,   ///< System::on_step returned false
  StepSizeTooSmall,  ///< the step size fell below h_min * max(1, |t|)
  MaxStepsExceeded,  ///< more than max_steps accepted steps
  NonFiniteState,    ///< the state (or the right-hand side) became NaN/Inf and could not be
                     ///< avoided by shrinking h
  Stalled,           ///< DOPRI5's step stayed below the stall floor for stall_steps steps
  Interrupted,       ///< the run's Interrupt was requested (e.g. Ctrl-C in Python)
  InProgress         ///< not ended yet: the result so far of a run advanced step by step
};

inline const char* to_string(IntegrationStatus status) {
  switch (status) {
    case IntegrationStatus::Success: return "Success";
    case IntegrationStatus::TerminalEvent: return "TerminalEvent";
    case IntegrationStatus::StoppedBySystem: return "StoppedBySystem";
    case IntegrationStatus::StepSizeTooSmall: return "StepSizeTooSmall";
    case IntegrationStatus::MaxStepsExceeded: return "MaxStepsExceeded";
    case IntegrationStatus::NonFiniteState: return "NonFiniteState";
    case IntegrationStatus::Stalled: return "Stalled";
    case IntegrationStatus::Interrupted: return "Interrupted";
    case IntegrationStatus::InProgress: return "InProgress";
  }
  return "Unknown";
}

/// Cooperative interruption of long runs (integrate(), batches). request() may be called from
/// any thread or from a signal handler (it only stores a lock-free atomic flag); the loops test
/// requested() every few steps. An optional poll function (the Python binding's check for
/// Ctrl-C) is run by check() on the thread that created the Interrupt only, at most once per
/// poll_interval, and requests the interruption when it returns true.
class Interrupt {
 public:
  using PollFunction = bool (*)(void* context);

  Interrupt() = default;
  explicit Interrupt(PollFunction poll, void* context = nullptr,
                     std::chrono::steady_clock::duration poll_interval = std::chrono::milliseconds(20))
      : poll_(poll), context_(context), interval_(poll_interval), owner_(std::this_thread::get_id()) {}
  Interrupt(const Interrupt&) = delete;
  Interrupt& operator=(const Interrupt&) = delete;

  void request() noexcept { flag_.store(true, std::memory_order_relaxed); }
  bool requested() const noexcept { return flag_.load(std::memory_order_relaxed); }

  /// requested(), after running the poll function if this is its thread and it is due.
  /// Cheap enough to call every few steps: a clock read only on the owning thread.
  bool check() noexcept {
    if (requested()) return true;
    if (poll_ != nullptr && std::this_thread::get_id() == owner_) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_poll_ >= interval_) {
        last_poll_ = now;
        if (poll_(context_)) request();
      }
    }
    return requested();
  }

 private:
  std::atomic<bool> flag_{false};
  PollFunction poll_ = nullptr;
  void* context_ = nullptr;
  std::chrono::steady_clock::duration interval_{};
  std::chrono::steady_clock::time_point last_poll_{};
  std::thread::id owner_{};
};

/// Options shared by both steppers (each uses the fields that concern it).
struct StepperOptions {
  double rtol = 1e-6;   ///< DOPRI5 relative tolerance
  double atol = 1e-9;   ///< DOPRI5 absolute tolerance
  double h_init = 0.0;  ///< DOPRI5 first step; 0 = automatic ([HNW] II.4 starting-step algorithm)
  double h_max = std::numeric_limits<double>::infinity();  ///< DOPRI5 maximum step
  double h_min = 1e-14;  ///< relative to max(1, |t|); a smaller step -> StepSizeTooSmall
  double dt = 1e-3;      ///< RK4 fixed step
  long max_steps = 50'000'000;     ///< maximum number of accepted steps
  /// Stall detection (DOPRI5): the run stops with Stalled when stall_steps consecutive accepted
  /// steps are all shorter than stall_step_rel * max(|t|, |t_end - t0|) -- at that pace the
  /// interval could not be covered (blow-up, chattering or a discontinuous right-hand side).
  /// Steps cut short to land on t_end, a breakpoint or an event do not count. 0 = off.
  long stall_steps = 10'000;
  double stall_step_rel = 1e-9;
  /// Checked by integrate() every kInterruptCheckSteps accepted steps (nullptr = never interrupted).
  Interrupt* interrupt = nullptr;
  double event_tol = 1e-12;        ///< absolute time tolerance of event location
  int event_interior_checks = 4;   ///< sign checks at this many interior points of each step
  /// Skip a step's interior event checks when the system's event_rate_bounds prove that no
  /// event function can change sign in the step (results are identical either way; false =
  /// always scan, for tests and comparisons).
  bool event_scan_shortcut = true;

  /// Throws std::invalid_argument naming the offending field, e.g.
  /// "StepperOptions.rtol must be > 0 (got -1)".
  void validate() const {
    auto fail = [](const char* field, const char* requirement, double value) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "StepperOptions.%s must be %s (got %.17g)", field,
                    requirement, value);
      throw std::invalid_argument(buf);
    };
    if (!(rtol > 0.0) || !std::isfinite(rtol)) fail("rtol", "> 0 and finite", rtol);
    if (!(atol > 0.0) || !std::isfinite(atol)) fail("atol", "> 0 and finite", atol);
    if (!(h_init >= 0.0) || !std::isfinite(h_init)) fail("h_init", ">= 0 and finite", h_init);
    if (!(h_max > 0.0)) fail("h_max", "> 0", h_max);
    if (!(h_min > 0.0) || !(h_min < 1.0)) fail("h_min", "in (0, 1)", h_min);
    if (!(dt > 0.0) || !std::isfinite(dt)) fail("dt", "> 0 and finite", dt);
    if (max_steps <= 0) fail("max_steps", "> 0", static_cast<double>(max_steps));
    if (stall_steps < 0) fail("stall_steps", ">= 0", static_cast<double>(stall_steps));
    if (!(stall_step_rel > 0.0) || !(stall_step_rel < 1.0))
      fail("stall_step_rel", "in (0, 1)", stall_step_rel);
    if (!(event_tol > 0.0) || !std::isfinite(event_tol))
      fail("event_tol", "> 0 and finite", event_tol);
    if (event_interior_checks < 0 || event_interior_checks > 1000)
      fail("event_interior_checks", "in [0, 1000]", event_interior_checks);
  }
};

struct IntegrationResult {
  IntegrationStatus status = IntegrationStatus::Success;
  double t = 0.0;        ///< time reached (t_end, event time, or where it failed)
  long n_steps = 0;      ///< accepted steps
  long n_rejected = 0;   ///< rejected trial steps (DOPRI5 only)
  long n_rhs = 0;        ///< right-hand-side evaluations (including re-steps at events)
  long n_event_scans = 0;  ///< accepted steps whose interior points were checked for events
  std::string message;   ///< empty on Success; explains every other status
};

/// The System concept, with no-op defaults. A system inherits this and *hides* (redefines, not
/// overrides: there is nothing virtual) the members it needs. dim() and rhs() are required.
///
/// Call order seen by a system, per accepted step [t_prev, t]:
///   rhs (stages, rejected retries included) -> on_event for each event in the step, in time
///   order -> on_step -> begin_step(t, x) (unless t == t_end) -> next_breakpoint(t).
/// When an event returns Restart/Stop, the step is first re-stepped exactly to the event time,
/// then on_event sees that re-stepped state, then on_step is called for the *cut* step
/// [t_prev, t_event] (s.x() is the pre-jump state), then the stepper restarts from the state
/// on_event returned. So for a logger, events come before the on_step of the step holding them.
/// (An event the system declares record-only is not re-stepped: on_event sees the dense output.)
struct SystemBase {
  // int dim() const;                                               -- required
  // void rhs(double t, const StateVector& x, StateVector& dxdt);    -- required (may be non-const);
  //                                       dxdt arrives sized dim(): write every component

  int num_events() const { return 0; }
  /// g[0..num_events()) at (t, x).
  void event_values(double /*t*/, const StateVector& /*x*/, double* /*g*/) const {}
  /// +1: rising crossings only, -1: falling only, 0: both.
  int event_direction(int /*i*/) const { return 0; }
  /// Called at every accepted point before the next step: sample and hold the control input
  /// here (zero-order hold over the step; rejected retries reuse it). A system that redefines
  /// it costs DOPRI5 its FSAL saving (one more rhs per step: the first stage must see the new
  /// input) -- unless its begin_step returns bool: true = "the held input changed" (e.g. only at
  /// sample instants), false = "unchanged, the FSAL stage is still valid".
  void begin_step(double /*t*/, const StateVector& /*x*/) {}
  /// The next time > t the stepper must land on exactly (e.g. the next sample instant).
  double next_breakpoint(double /*t*/) const { return std::numeric_limits<double>::infinity(); }
  /// Event i crossed at time t in `direction` (+1/-1); x is the (re-stepped) state there and may
  /// be modified (a jump map; the change is used only for Restart and Stop).
  EventAction on_event(int /*i*/, double /*t*/, StateVector& /*x*/, int /*direction*/) {
    return EventAction::Continue;
  }
  /// Optional: true if on_event(i, t, x, direction) is known in advance to return Continue
  /// without changing x (the event is only recorded). The driver then hands on_event the dense
  /// output at the located time instead of re-stepping exactly to it (saves a step's worth of
  /// right-hand sides; the state has the interpolant's accuracy, see integrate()). Should
  /// on_event nevertheless return Restart/Stop, the step is re-stepped exactly to the event
  /// time and cut there, and the stepper restarts from the state on_event returned.
  bool event_is_record_only(int /*i*/, int /*direction*/) const { return false; }
  /// Optional event-scan shortcut: fill R[0..num_events()) with bounds
  ///   R[i] >= |d/dt g_i(tau, y(tau))|  for all tau in [s.t_prev(), s.t()],
  /// y the stepper's dense output of the step just taken (s.derivative_bound(j) bounds |y_j'|
  /// there), and return true. Return false (the default) to have every step scanned.
  template <class Stepper>
  bool event_rate_bounds(const Stepper& /*s*/, double* /*R*/) const {
    return false;
  }
  /// After each accepted (or cut) step; s.t_prev(), s.t(), s.x(), s.x_prev() and s.dense(t, out)
  /// for t in [t_prev, t] are valid. Return false to stop (StoppedBySystem).
  template <class Stepper>
  bool on_step(const Stepper& /*s*/) {
    return true;
  }
};

namespace detail {

/// x.allFinite() without Eigen's two comparisons per entry: x_i * 0 is 0 for finite x_i and
/// NaN for +-Inf and NaN, so the sum is 0 exactly when every entry is finite.
inline bool all_finite(const StateVector& x) {
  // Two sums (half the dependency chain): the answer does not depend on the order.
  const Eigen::Index n = x.size();
  double a = 0.0, b = 0.0;
  Eigen::Index i = 0;
  for (; i + 1 < n; i += 2) a += x[i] * 0.0, b += x[i + 1] * 0.0;
  if (i < n) a += x[i] * 0.0;
  return a + b == 0.0;
}

/// RMS norm of v ./ scale ([HNW] II.4, eq. (4.11)).
inline double rms_scaled(const StateVector& v, const StateVector& scale) {
  const Eigen::Index n = v.size();
  if (n == 0) return 0.0;
  return std::sqrt((v.array() / scale.array()).square().sum() / static_cast<double>(n));
}

/// Step towards t_limit: the step h, shortened to land exactly on t_limit when the remainder
/// is within `stretch` * h (so no sliver step is left behind).
struct StepPlan {
  double h;
  bool lands;
};
inline StepPlan plan_step(double t, double t_limit, double h, double stretch) {
  const double remaining = t_limit - t;
  if (remaining <= h * stretch) return {remaining, true};
  return {h, false};
}
/// RK4's stretch: a last step within dt (1 + 1e-9) of t_limit lands on it.
inline constexpr double kRk4Stretch = 1.0 + 1e-9;

/// [HNW] II.4 starting step for a method of order `order` at (t, x), f0 = f(t, x): h0 from
/// |x|/|f|, one explicit Euler probe for the second derivative, h1 = (0.01 / max(|f|, |f'|))^(1/order);
/// result min(100 h0, h1, h_max, t_bound - t). scale, probe, f1, diff: scratch of the stepper.
template <class System>
double starting_step(System& sys, double t, const StateVector& x, const StateVector& f0, int order,
                     const StepperOptions& opts, double t_bound, StateVector& scale, StateVector& probe,
                     StateVector& f1, StateVector& diff, long& n_rhs) {
  scale = (opts.atol + opts.rtol * x.array().abs()).matrix();
  const double d0 = rms_scaled(x, scale);
  const double d1n = rms_scaled(f0, scale);
  double h0 = (d0 < 1e-5 || d1n < 1e-5) ? 1e-6 : 0.01 * d0 / d1n;
  if (!(h0 > 0.0) || !std::isfinite(h0)) h0 = 1e-6;  // |x| or |f| overflowed the norm
  // Capped by the interval (the probe must not evaluate f past t_end) but not by t_limit: a
  // breakpoint close ahead must not make the first step (and all after it) tiny.
  const double interval = t_bound - t;
  h0 = std::min({h0, opts.h_max, interval});
  probe.noalias() = x + h0 * f0;
  sys.rhs(t + h0, probe, f1);
  ++n_rhs;
  diff = f1 - f0;
  const double d2 = rms_scaled(diff, scale) / h0;
  const double dmax = std::max(d1n, d2);
  double h1;
  if (!std::isfinite(d2)) {
    h1 = 1e-3 * h0;  // the probe blew up: start cautiously, the controller takes over
  } else if (dmax <= 1e-15) {
    h1 = std::max(1e-6, 1e-3 * h0);
  } else {
    h1 = std::pow(0.01 / dmax, 1.0 / order);
  }
  const double h = std::min({100.0 * h0, h1, opts.h_max, interval});
  return h > 0.0 ? h : h0;  // NaN-safe: h1 may be NaN if the probe's f overflowed
}

}  // namespace detail

// ----------------------------------------------------------------------------------------------
// Rk4
// ----------------------------------------------------------------------------------------------

/// Classic fourth-order Runge-Kutta with fixed step opts.dt ([HNW] II.1, Table 1.2). The last
/// step before t_end or a breakpoint is shortened to land on it exactly; a remainder below
/// 1e-9 dt is merged into the previous step instead of being taken as a sliver.
/// Dense output: the 3rd-order continuous extension built from the four stages ([HNW] II.6):
///   b1(s) = s - 3s^2/2 + 2s^3/3,  b2 = b3 = s^2 - 2s^3/3,  b4 = -s^2/2 + 2s^3/3.
class Rk4 {
 public:
  static constexpr int order = 4;
  static constexpr const char* name = "RK4";

  template <class System>
  void reset(System& sys, double t0, const StateVector& x0, const StepperOptions& opts) {
    opts_ = opts;
    const int n = sys.dim();
    for (auto& k : k_) k.setZero(n);
    stage_.setZero(n);
    n_steps_ = n_rejected_ = n_rhs_ = 0;
    restart(t0, x0);
  }

  /// The interval of the run (integrate() calls it after reset): nothing to do for a fixed step.
  void set_interval(double /*t0*/, double /*t_end*/) {}

  /// Restart at (t, x) keeping options and counters (used after an event cut; keep_step is
  /// meaningless for a fixed step).
  void restart(double t, const StateVector& x, bool /*keep_step*/ = false) {
    t_ = t_prev_ = t;
    x_ = x_prev_ = x;
    h_ = 0.0;
  }

  /// One step towards t_limit (> t()), never past it. Always accepted.
  template <class System>
  IntegrationStatus step(System& sys, double t_limit) {
    if (!(t_limit > t_)) return IntegrationStatus::StepSizeTooSmall;
    const detail::StepPlan plan = detail::plan_step(t_, t_limit, opts_.dt, detail::kRk4Stretch);
    t_prev_ = t_;
    x_prev_ = x_;
    advance(sys, plan.h);
    t_ = plan.lands ? t_limit : t_prev_ + plan.h;
    ++n_steps_;
    return IntegrationStatus::Success;
  }

  /// Nothing to do: every RK4 step evaluates its first stage afresh.
  void input_changed() {}

  /// Recompute the last step exactly from (t_prev, x_prev) to t_target in (t_prev, t], with the
  /// same held input (begin_step is not called). Returns false if the result is not finite.
  template <class System>
  bool restep_to(System& sys, double t_target) {
    advance(sys, t_target - t_prev_);
    t_ = t_target;
    return detail::all_finite(x_);
  }

  /// Continuous extension on [t_prev, t] (extrapolates outside).
  void dense(double t, StateVector& out) const {
    if (h_ == 0.0) {
      out = x_;
      return;
    }
    const double s = (t - t_prev_) / h_;
    const double s2 = s * s, s3 = s2 * s;
    const double b1 = s - 1.5 * s2 + (2.0 / 3.0) * s3;
    const double b23 = s2 - (2.0 / 3.0) * s3;
    const double b4 = -0.5 * s2 + (2.0 / 3.0) * s3;
    out.noalias() = x_prev_ + h_ * (b1 * k_[0] + b23 * (k_[1] + k_[2]) + b4 * k_[3]);
  }

  /// A bound on |d/dt dense(t)_j| over the last step: the derivative of the continuous extension
  /// is the quadratic a + b s + c s^2 (s in [0, 1]) with a = k1, b = -3 k1 + 2 (k2 + k3) - k4,
  /// c = 2 k1 - 2 (k2 + k3) + 2 k4, so |a| + |b| + |c| bounds it (up to round-off).
  double derivative_bound(int j) const {
    const double k1 = k_[0][j], k23 = k_[1][j] + k_[2][j], k4 = k_[3][j];
    return std::abs(k1) + std::abs(-3.0 * k1 + 2.0 * k23 - k4) +
           std::abs(2.0 * k1 - 2.0 * k23 + 2.0 * k4);
  }

  double t() const { return t_; }
  double t_prev() const { return t_prev_; }
  const StateVector& x() const { return x_; }
  const StateVector& x_prev() const { return x_prev_; }
  double h() const { return h_; }  ///< size of the last step
  double h_failed() const { return h_; }  ///< for messages (RK4 steps never fail)
  long n_steps() const { return n_steps_; }
  long n_rejected() const { return n_rejected_; }
  long n_rhs() const { return n_rhs_; }
  /// For the event driver: a step restored after exact re-steps keeps their evaluation count.
  void set_n_rhs(long n) { n_rhs_ = n; }

 private:
  /// Four stages from (t_prev_, x_prev_) with step h; writes x_ and h_. Plain loops over the
  /// entries (the same operations per entry as the Eigen expressions x_prev + (h/2) k etc., so
  /// the same bits, without Eigen's alignment peeling for a runtime size).
  template <class System>
  void advance(System& sys, double h) {
    const double t0 = t_prev_;
    const int n = static_cast<int>(x_prev_.size());
    // Distinct buffers: __restrict spares the vectoriser its run-time overlap checks.
    const double* __restrict xp = x_prev_.data();
    double* __restrict st = stage_.data();
    // Unrolled (fewer loop instructions; each entry's operations are the same, so the same bits).
    auto stage = [&](double c, const StateVector& k) {
      const double* __restrict kd = k.data();
      HSUV_UNROLL(4)
      for (int i = 0; i < n; ++i) st[i] = xp[i] + c * kd[i];
    };
    sys.rhs(t0, x_prev_, k_[0]);
    stage(0.5 * h, k_[0]);
    sys.rhs(t0 + 0.5 * h, stage_, k_[1]);
    stage(0.5 * h, k_[1]);
    sys.rhs(t0 + 0.5 * h, stage_, k_[2]);
    stage(h, k_[2]);
    sys.rhs(t0 + h, stage_, k_[3]);
    x_.resize(n);
    const double h6 = h / 6.0;
    const double* __restrict k0 = k_[0].data();
    const double* __restrict k1 = k_[1].data();
    const double* __restrict k2 = k_[2].data();
    const double* __restrict k3 = k_[3].data();
    double* __restrict x = x_.data();
    HSUV_UNROLL(4)
    for (int i = 0; i < n; ++i) x[i] = xp[i] + h6 * (k0[i] + 2.0 * k1[i] + 2.0 * k2[i] + k3[i]);
    h_ = h;
    n_rhs_ += 4;
  }

  StepperOptions opts_;
  double t_ = 0.0, t_prev_ = 0.0, h_ = 0.0;
  StateVector x_, x_prev_, stage_;
  std::array<StateVector, 4> k_;
  long n_steps_ = 0, n_rejected_ = 0, n_rhs_ = 0;
};

// ----------------------------------------------------------------------------------------------
// The adaptive step loop of Dopri5 and Dop853
// ----------------------------------------------------------------------------------------------

namespace detail {
/// The adaptive step-size controller's state carried from one accepted step to the next (one
/// type for Dopri5 and Dop853).
struct StepControl {
  double h_next = 0.0;     ///< proposal for the next step (0 = automatic)
  double err_old = 1e-4;   ///< the PI controller's memory (unused without one)
  long n_small_steps = 0;  ///< consecutive accepted steps below the stall floor
};
/// A planned trial step (EmbeddedRungeKutta::plan_trial).
struct Trial {
  StepPlan plan;
  double h_cap;
  bool too_small;
};
}  // namespace detail

/// What Dopri5 and Dop853 share, written once (CRTP: `Method` is the stepper): the step-size
/// plan, the accept/reject loop with Hairer's controller, stall detection, FSAL and restarts.
/// Method supplies its tableau's parts: the constants order, name, kAlpha (the error's exponent),
/// kBeta (PI memory, 0 = none), kSafety, kFacMin, kFacMax; and advance(sys, t0, y0, h) (stages
/// 1.. and y1 -> stage_), error_norm(h), complete_trial(sys, t_new) (whatever else an accepted
/// trial needs; false if it is not finite), accept_state(h, t_new), resize_stages(n),
/// restart_dense() and bind(sys). k_[Stages - 1] is f(t + h, y1), the next step's first stage.
template <class Method, int Stages>
class EmbeddedRungeKutta {
 public:
  using StepControl = detail::StepControl;
  using Trial = detail::Trial;

  template <class System>
  void reset(System& sys, double t0, const StateVector& x0, const StepperOptions& opts) {
    opts_ = opts;
    const int n = sys.dim();
    for (auto& k : k_) k.setZero(n);
    self().resize_stages(n);
    stage_.setZero(n);
    scratch_.setZero(n);
    n_steps_ = n_rejected_ = n_rhs_ = 0;
    t_bound_ = std::numeric_limits<double>::infinity();
    span_ = 0.0;
    n_small_steps_ = 0;
    self().bind(sys);
    restart(t0, x0);
  }

  /// The interval of the run (integrate() calls it after reset): no right-hand side is ever
  /// evaluated past t_end (the starting-step probe included), and the stall floor scales with
  /// max(|t|, t_end - t0).
  void set_interval(double t0, double t_end) {
    t_bound_ = t_end;
    span_ = std::isfinite(t_end) ? std::abs(t_end - t0) : 0.0;  // t_end = inf: relative to |t|
  }

  /// Restart at (t, x) keeping options and counters: the FSAL stage is invalidated (the state or
  /// the dynamics may have changed). keep_step = false: the first step is re-selected as after
  /// reset() (h_init, or the automatic starting step); true (a cut without a jump: the solution
  /// is continuous there): the step-size proposal of the last accepted step and the PI memory
  /// are kept (h_max and the distance to the next landing point still apply).
  void restart(double t, const StateVector& x, bool keep_step = false) {
    t_ = t_prev_ = t;
    x_ = x_prev_ = x;
    h_ = 0.0;
    if (!(keep_step && h_next_ > 0.0)) {
      h_next_ = opts_.h_init;  // 0 -> automatic at the next step
      err_old_ = 1e-4;
    }
    last_rejected_ = false;
    last_trial_non_finite_ = false;
    fsal_ = Fsal::Invalid;
    self().restart_dense();
  }

  /// The controller's state after an accepted step, and its restoration (after reset() or a
  /// restart: the next step continues as if the run had not been cut there).
  StepControl step_control() const { return {h_next_, err_old_, n_small_steps_}; }
  void resume_step_control(const StepControl& c) {
    h_next_ = c.h_next;
    err_old_ = c.err_old;
    n_small_steps_ = c.n_small_steps;
  }

  /// The trial step from t towards t_limit (> t) with the proposal h_next: capped by h_max,
  /// stretched by up to 1% to land on t_limit (Hairer), never beyond h_max. `too_small`: h is
  /// not a usable step (<= 0, NaN, or below h_min * max(1, |t|) without landing).
  static Trial plan_trial(double t, double t_limit, double h_next, const StepperOptions& o) {
    const double h_cap = std::min(h_next, o.h_max);
    const double stretch = std::min(1.01, o.h_max / h_cap);
    const detail::StepPlan plan = detail::plan_step(t, t_limit, h_cap, stretch);
    const bool too_small = !(plan.h > 0.0) || (!plan.lands && !(plan.h >= o.h_min * std::max(1.0, std::abs(t))));
    return {plan, h_cap, too_small};
  }

  /// The controller: the next step after a trial of size h with the finite error err (accepted
  /// if err <= 1). Accepted: h / clamp(err^alpha / err_old^beta / safety, 1/facmax, 1/facmin),
  /// no growth right after a rejection, and a step shortened to land keeps the plan it was cut
  /// from (else a landing sliver before a breakpoint would collapse h). Rejected:
  /// h / min(1/facmin, err^alpha / safety).
  static double proposal(double err, double err_old, const Trial& trial, bool last_rejected) {
    const double h = trial.plan.h;
    const double err_pow = std::pow(err, Method::kAlpha);
    if (!(err <= 1.0)) return h / std::min(1.0 / Method::kFacMin, err_pow / Method::kSafety);
    double fac = err_pow;
    if constexpr (Method::kBeta != 0.0) fac = fac / std::pow(err_old, Method::kBeta);
    fac = std::clamp(fac / Method::kSafety, 1.0 / Method::kFacMax, 1.0 / Method::kFacMin);  // h_new = h / fac
    double h_new = h / fac;
    if (last_rejected) h_new = std::min(h_new, h);
    if (trial.plan.lands && h < trial.h_cap) h_new = std::max(h_new, trial.h_cap);
    return h_new;
  }
  /// The PI memory after an accepted step with error err.
  static double next_err_old(double err) { return std::max(err, 1e-4); }
  /// True if an accepted step of size h (not cut to land) that reached t counts towards the
  /// stall limit (span: the run's t_end - t0).
  static bool is_small_step(double h, double t, double span, const StepperOptions& o) {
    return h < o.stall_step_rel * std::max(std::abs(t), span);
  }

  /// One accepted step towards t_limit (> t()), never past it; retries rejected trials
  /// internally. Returns Success, StepSizeTooSmall, NonFiniteState or Stalled. Every step-size
  /// test is written so that a NaN fails it (a NaN step size ends the run, never loops).
  template <class System>
  IntegrationStatus step(System& sys, double t_limit) {
    if (!(t_limit > t_)) return IntegrationStatus::StepSizeTooSmall;
    self().bind(sys);
    if (!prepare_first_stage(sys)) {
      h_failed_ = 0.0;
      return IntegrationStatus::NonFiniteState;  // f(t, x) itself is not finite
    }
    for (;;) {
      const Trial trial = plan_trial(t_, t_limit, h_next_, opts_);
      const detail::StepPlan& plan = trial.plan;
      if (trial.too_small) {
        h_failed_ = plan.h;
        return (last_trial_non_finite_ || std::isnan(plan.h)) ? IntegrationStatus::NonFiniteState
                                                               : IntegrationStatus::StepSizeTooSmall;
      }
      self().advance(sys, t_, x_, plan.h);
      const double err = self().error_norm(plan.h);
      const double t_new = plan.lands ? t_limit : t_ + plan.h;
      bool finite = std::isfinite(err) && detail::all_finite(stage_);
      if (finite && err <= 1.0) finite = self().complete_trial(sys, t_new);
      if (!finite) {
        last_trial_non_finite_ = true;
        reject(plan.h * Method::kFacMin);
        continue;
      }
      last_trial_non_finite_ = false;
      const double h_new = proposal(err, err_old_, trial, last_rejected_);
      if (!(err <= 1.0)) {
        reject(h_new);
        continue;
      }
      err_old_ = next_err_old(err);
      last_rejected_ = false;
      accept(plan.h, t_new);
      h_next_ = h_new;
      if (!plan.lands && opts_.stall_steps > 0) {
        n_small_steps_ = is_small_step(plan.h, t_, span_, opts_) ? n_small_steps_ + 1 : 0;
        if (n_small_steps_ >= opts_.stall_steps) {
          h_failed_ = plan.h;
          return IntegrationStatus::Stalled;  // the step is accepted: t(), x() are valid
        }
      }
      return IntegrationStatus::Success;
    }
  }

  /// The system's held input changed at the current point (begin_step sampled): the FSAL
  /// stage f(t, x), computed with the old input, must be evaluated again.
  void input_changed() { fsal_ = Fsal::Invalid; }

  double t() const { return t_; }
  double t_prev() const { return t_prev_; }
  const StateVector& x() const { return x_; }
  const StateVector& x_prev() const { return x_prev_; }
  double h() const { return h_; }            ///< size of the last accepted step
  double h_next() const { return h_next_; }  ///< proposal for the next step (0 = automatic)
  double h_failed() const { return h_failed_; }  ///< the step size that failed h_min
  long n_steps() const { return n_steps_; }
  long n_rejected() const { return n_rejected_; }
  long n_rhs() const { return n_rhs_; }
  /// For the event driver: a step restored after exact re-steps keeps their evaluation count.
  void set_n_rhs(long n) { n_rhs_ = n; }

 protected:
  enum class Fsal { Invalid, InLastStage, Ready };

  Method& self() { return static_cast<Method&>(*this); }

  /// Makes k_[0] = f(t_, x_): FSAL shift, or a fresh evaluation (+ automatic first step).
  /// Returns false if a fresh f(t_, x_) is not finite (no step size can help then).
  template <class System>
  bool prepare_first_stage(System& sys) {
    if (fsal_ == Fsal::InLastStage) {
      k_[0] = k_[Stages - 1];
    } else if (fsal_ == Fsal::Invalid) {
      sys.rhs(t_, x_, k_[0]);
      ++n_rhs_;
      if (!detail::all_finite(k_[0])) return false;
      if (!(h_next_ > 0.0)) h_next_ = initial_step(sys);
    }
    fsal_ = Fsal::Ready;
    return true;
  }

  /// [HNW] II.4 starting step (detail::starting_step with the method's order).
  template <class System>
  double initial_step(System& sys) {
    return detail::starting_step(sys, t_, x_, k_[0], Method::order, opts_, t_bound_, scratch_, stage_, k_[1], k_[2],
                                 n_rhs_);
  }

  void reject(double h_new) {
    h_next_ = h_new;
    last_rejected_ = true;
    ++n_rejected_;
  }

  void accept(double h, double t_new) {
    t_prev_ = t_;
    x_prev_ = x_;
    self().accept_state(h, t_new);
    ++n_steps_;
  }

  StepperOptions opts_;
  double t_ = 0.0, t_prev_ = 0.0, h_ = 0.0, h_next_ = 0.0, h_failed_ = 0.0;
  double t_bound_ = std::numeric_limits<double>::infinity(), span_ = 0.0;
  long n_small_steps_ = 0;  ///< consecutive accepted steps below the stall floor
  double err_old_ = 1e-4;
  bool last_rejected_ = false, last_trial_non_finite_ = false;
  Fsal fsal_ = Fsal::Invalid;
  StateVector x_, x_prev_, scratch_;
  mutable StateVector stage_;  // mutable: Dop853's dense output evaluates stages on demand
  std::array<StateVector, Stages> k_;
  mutable long n_rhs_ = 0;
  long n_steps_ = 0, n_rejected_ = 0;
};

// ----------------------------------------------------------------------------------------------
// Dopri5
// ----------------------------------------------------------------------------------------------

/// Dormand-Prince 5(4) ([HNW] II.5, Table 5.2), local extrapolation, FSAL (7 stages, 6 new
/// right-hand-side evaluations per step).
///  * Error: RMS of h * sum(e_i k_i) scaled by sc = atol + rtol * max(|y0|, |y1|) ([HNW] (4.11)).
///  * PI step-size control as in Hairer's DOPRI5: fac = err^alpha / err_old^beta, beta = 0.04,
///    alpha = 0.2 - 0.75 beta, safety 0.9, h_new/h in [0.2, 10], no growth right after a
///    rejection.
///  * A non-finite trial state (or error) counts as a rejection and shrinks h by facmin.
///  * Dense output: Shampine's 4th-order continuous extension [Sha], in the form of Hairer's
///    CONTD5 (identical to scipy's RK45 matrix P).
///  * Automatic initial step: [HNW] II.4, "starting step size" algorithm (Hairer's HINIT).
class Dopri5 : public EmbeddedRungeKutta<Dopri5, 7> {
  using Base = EmbeddedRungeKutta<Dopri5, 7>;
  friend Base;

 public:
  static constexpr int order = 5;
  static constexpr const char* name = "DOPRI5";
  // Step-size controller (Hairer's DOPRI5 defaults).
  static constexpr double kBeta = 0.04, kAlpha = 0.2 - 0.75 * kBeta, kSafety = 0.9;
  static constexpr double kFacMin = 0.2, kFacMax = 10.0;

  /// Recompute the last step exactly from (t_prev, x_prev) to t_target in (t_prev, t], with the
  /// same held input (full 5th order, unlike the interpolant). Returns false if not finite.
  template <class System>
  bool restep_to(System& sys, double t_target) {
    // k_[0] still holds f(t_prev, x_prev): the FSAL shift happens only when the next step starts.
    const double h = t_target - t_prev_;
    advance(sys, t_prev_, x_prev_, h);
    accept_state(h, t_target);
    return detail::all_finite(x_);
  }

  /// 4th-order dense output on [t_prev, t] (extrapolates outside), Hairer's CONTD5.
  void dense(double t, StateVector& out) const {
    if (h_ == 0.0) {
      out = x_;
      return;
    }
    const double s = (t - t_prev_) / h_, s1 = 1.0 - s;
    out.noalias() = dense_coeff_[0] +
                    s * (dense_coeff_[1] +
                         s1 * (dense_coeff_[2] + s * (dense_coeff_[3] + s1 * dense_coeff_[4])));
  }

  /// A bound on |d/dt dense(t)_j| over the last step: with r0..r4 the CONTD5 coefficients,
  /// h y' = r1 + (1 - 2s) r2 + (2s - 3s^2) r3 + 2s (1 - s)(1 - 2s) r4, and on s in [0, 1] the
  /// three factors are bounded by 1, 1 and sqrt(3)/9 < 0.2 (up to round-off).
  double derivative_bound(int j) const {
    if (h_ == 0.0) return 0.0;
    const auto& r = dense_coeff_;
    return (std::abs(r[1][j]) + std::abs(r[2][j]) + std::abs(r[3][j]) + 0.2 * std::abs(r[4][j])) /
           std::abs(h_);
  }

  // Butcher tableau, [HNW] Table 5.2; e_i = b_i - bhat_i (public: the lanes kernel steps with it).
  static constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
  static constexpr double a21 = 1.0 / 5;
  static constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
  static constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
  static constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                          a54 = -212.0 / 729;
  static constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                          a64 = 49.0 / 176, a65 = -5103.0 / 18656;
  static constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192,
                          a75 = -2187.0 / 6784, a76 = 11.0 / 84;
  static constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920,
                          e5 = -17253.0 / 339200, e6 = 22.0 / 525, e7 = -1.0 / 40;
  // Dense output [Sha] (DOPRI5's D1..D7; the last column of scipy's RK45 P).
  static constexpr double d1 = -12715105075.0 / 11282082432.0,
                          d3 = 87487479700.0 / 32700410799.0,
                          d4 = -10690763975.0 / 1880347072.0,
                          d5 = 701980252875.0 / 199316789632.0,
                          d6 = -1453857185.0 / 822651844.0, d7 = 69997945.0 / 29380423.0;

 private:
  /// Stages 2..7 from (t0, y0) with step h, k_[0] = f(t0, y0) given; y1 -> stage_ at the end.
  template <class System>
  void advance(System& sys, double t0, const StateVector& y0, double h) {
    stage_.noalias() = y0 + (h * a21) * k_[0];
    sys.rhs(t0 + c2 * h, stage_, k_[1]);
    stage_.noalias() = y0 + h * (a31 * k_[0] + a32 * k_[1]);
    sys.rhs(t0 + c3 * h, stage_, k_[2]);
    stage_.noalias() = y0 + h * (a41 * k_[0] + a42 * k_[1] + a43 * k_[2]);
    sys.rhs(t0 + c4 * h, stage_, k_[3]);
    stage_.noalias() = y0 + h * (a51 * k_[0] + a52 * k_[1] + a53 * k_[2] + a54 * k_[3]);
    sys.rhs(t0 + c5 * h, stage_, k_[4]);
    stage_.noalias() =
        y0 + h * (a61 * k_[0] + a62 * k_[1] + a63 * k_[2] + a64 * k_[3] + a65 * k_[4]);
    sys.rhs(t0 + h, stage_, k_[5]);
    stage_.noalias() =
        y0 + h * (a71 * k_[0] + a73 * k_[2] + a74 * k_[3] + a75 * k_[4] + a76 * k_[5]);
    sys.rhs(t0 + h, stage_, k_[6]);  // FSAL: f(t0 + h, y1) is the next step's first stage
    n_rhs_ += 6;
  }

  /// Hairer's error norm of the embedded 4th-order estimate (stage_ holds y1).
  double error_norm(double h) {
    scratch_.noalias() =
        h * (e1 * k_[0] + e3 * k_[2] + e4 * k_[3] + e5 * k_[4] + e6 * k_[5] + e7 * k_[6]);
    const Eigen::Index n = x_.size();
    if (n == 0) return 0.0;
    double sum = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double sc = opts_.atol + opts_.rtol * std::max(std::abs(x_[i]), std::abs(stage_[i]));
      const double r = scratch_[i] / sc;
      sum += r * r;
    }
    return std::sqrt(sum / static_cast<double>(n));
  }

  /// x_ <- y1 and the CONTD5 coefficients of the step [t_prev_, t_new] taken with step h.
  void accept_state(double h, double t_new) {
    t_ = t_new;
    x_ = stage_;
    h_ = h;
    fsal_ = Fsal::InLastStage;
    auto& r = dense_coeff_;
    r[0] = x_prev_;
    r[1] = x_ - x_prev_;
    r[2] = h * k_[0] - r[1];
    r[3] = r[1] - h * k_[6] - r[2];
    r[4] = h * (d1 * k_[0] + d3 * k_[2] + d4 * k_[3] + d5 * k_[4] + d6 * k_[5] + d7 * k_[6]);
  }

  void resize_stages(int n) {
    for (auto& r : dense_coeff_) r.setZero(n);
  }
  void restart_dense() {
    dense_coeff_[0] = x_;  // dense() is the constant x until a step is taken
    for (int i = 1; i < 5; ++i) dense_coeff_[i].setZero(x_.size());
  }
  template <class System>
  void bind(System&) {}
  /// An accepted trial needs nothing more (f(t + h, y1) is the 7th stage).
  template <class System>
  bool complete_trial(System&, double) {
    return true;
  }

  std::array<StateVector, 5> dense_coeff_;
};

// ----------------------------------------------------------------------------------------------
// Dop853
// ----------------------------------------------------------------------------------------------

/// The coefficients of Dormand and Prince's 8(5,3) pair and its 7th-order dense output, as in
/// Hairer's code DOP853 ([HNW] II.5 and II.6, [PD]). Stages 0..11 make a step, stage 12 is
/// f(t + h, y1) (the next step's first stage), stages 13..15 serve only the dense output.
/// Stage i is evaluated at t + c[i] h on y0 + h sum_j a[i][j] k_j; row 12 of a holds the
/// weights b of the 8th-order solution. tests/cpp/test_dop853.cpp checks the order conditions.
namespace dop853 {
inline constexpr double c[16] = {
    0.0, 0.526001519587677318785587544488e-01, 0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510, 0.281649658092772603273242802490,
    0.333333333333333333333333333333, 0.25, 0.307692307692307692307692307692,
    0.651282051282051282051282051282, 0.6, 0.857142857142857142857142857142, 1.0, 1.0, 0.1, 0.2,
    0.777777777777777777777777777778};
inline constexpr double a[16][16] = {
    {},
    {5.26001519587677318785587544488e-2},
    {1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2},
    {2.95875854768068491816892993775e-2, 0.0, 8.87627564304205475450678981324e-2},
    {2.41365134159266685502369798665e-1, 0.0, -8.84549479328286085344864962717e-1,
     9.24834003261792003115737966543e-1},
    {3.7037037037037037037037037037e-2, 0.0, 0.0, 1.70828608729473871279604482173e-1,
     1.25467687566822425016691814123e-1},
    {3.7109375e-2, 0.0, 0.0, 1.70252211019544039314978060272e-1, 6.02165389804559606850219397283e-2,
     -1.7578125e-2},
    {3.70920001185047927108779319836e-2, 0.0, 0.0, 1.70383925712239993810214054705e-1,
     1.07262030446373284651809199168e-1, -1.53194377486244017527936158236e-2,
     8.27378916381402288758473766002e-3},
    {6.24110958716075717114429577812e-1, 0.0, 0.0, -3.36089262944694129406857109825,
     -8.68219346841726006818189891453e-1, 2.75920996994467083049415600797e1,
     2.01540675504778934086186788979e1, -4.34898841810699588477366255144e1},
    {4.77662536438264365890433908527e-1, 0.0, 0.0, -2.48811461997166764192642586468,
     -5.90290826836842996371446475743e-1, 2.12300514481811942347288949897e1,
     1.52792336328824235832596922938e1, -3.32882109689848629194453265587e1,
     -2.03312017085086261358222928593e-2},
    {-9.3714243008598732571704021658e-1, 0.0, 0.0, 5.18637242884406370830023853209,
     1.09143734899672957818500254654, -8.14978701074692612513997267357,
     -1.85200656599969598641566180701e1, 2.27394870993505042818970056734e1,
     2.49360555267965238987089396762, -3.0467644718982195003823669022},
    {2.27331014751653820792359768449, 0.0, 0.0, -1.05344954667372501984066689879e1,
     -2.00087205822486249909675718444, -1.79589318631187989172765950534e1,
     2.79488845294199600508499808837e1, -2.85899827713502369474065508674,
     -8.87285693353062954433549289258, 1.23605671757943030647266201528e1,
     6.43392746015763530355970484046e-1},
    {5.42937341165687622380535766363e-2, 0.0, 0.0, 0.0, 0.0, 4.45031289275240888144113950566,
     1.89151789931450038304281599044, -5.8012039600105847814672114227,
     3.1116436695781989440891606237e-1, -1.52160949662516078556178806805e-1,
     2.01365400804030348374776537501e-1, 4.47106157277725905176885569043e-2},
    {5.61675022830479523392909219681e-2, 0.0, 0.0, 0.0, 0.0, 0.0,
     2.53500210216624811088794765333e-1, -2.46239037470802489917441475441e-1,
     -1.24191423263816360469010140626e-1, 1.5329179827876569731206322685e-1,
     8.20105229563468988491666602057e-3, 7.56789766054569976138603589584e-3, -8.298e-3},
    {3.18346481635021405060768473261e-2, 0.0, 0.0, 0.0, 0.0, 2.83009096723667755288322961402e-2,
     5.35419883074385676223797384372e-2, -5.49237485713909884646569340306e-2, 0.0, 0.0,
     -1.08347328697249322858509316994e-4, 3.82571090835658412954920192323e-4,
     -3.40465008687404560802977114492e-4, 1.41312443674632500278074618366e-1},
    {-4.28896301583791923408573538692e-1, 0.0, 0.0, 0.0, 0.0, -4.69762141536116384314449447206,
     7.68342119606259904184240953878, 4.06898981839711007970213554331,
     3.56727187455281109270669543021e-1, 0.0, 0.0, 0.0, -1.39902416515901462129418009734e-3,
     2.9475147891527723389556272149, -9.15095847217987001081870187138}};
inline constexpr double e5[12] = {
    0.1312004499419488073250102996e-1, 0.0, 0.0, 0.0, 0.0, -0.1225156446376204440720569753e+1,
    -0.4957589496572501915214079952, 0.1664377182454986536961530415e+1,
    -0.3503288487499736816886487290, 0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1, -0.2235530786388629525884427845e-1};
inline constexpr double bhh[3] = {0.244094488188976377952755905512, 0.733846688281611857341361741547, 0.220588235294117647058823529412e-1};
inline constexpr double d[4][16] = {
    {-0.84289382761090128651353491142e+1, 0.0, 0.0, 0.0, 0.0, 0.56671495351937776962531783590,
     -0.30689499459498916912797304727e+1, 0.23846676565120698287728149680e+1,
     0.21170345824450282767155149946e+1, -0.87139158377797299206789907490,
     0.22404374302607882758541771650e+1, 0.63157877876946881815570249290,
     -0.88990336451333310820698117400e-1, 0.18148505520854727256656404962e+2,
     -0.91946323924783554000451984436e+1, -0.44360363875948939664310572000e+1},
    {0.10427508642579134603413151009e+2, 0.0, 0.0, 0.0, 0.0, 0.24228349177525818288430175319e+3,
     0.16520045171727028198505394887e+3, -0.37454675472269020279518312152e+3,
     -0.22113666853125306036270938578e+2, 0.77334326684722638389603898808e+1,
     -0.30674084731089398182061213626e+2, -0.93321305264302278729567221706e+1,
     0.15697238121770843886131091075e+2, -0.31139403219565177677282850411e+2,
     -0.93529243588444783865713862664e+1, 0.35816841486394083752465898540e+2},
    {0.19985053242002433820987653617e+2, 0.0, 0.0, 0.0, 0.0, -0.38703730874935176555105901742e+3,
     -0.18917813819516756882830838328e+3, 0.52780815920542364900561016686e+3,
     -0.11573902539959630126141871134e+2, 0.68812326946963000169666922661e+1,
     -0.10006050966910838403183860980e+1, 0.77771377980534432092869265740,
     -0.27782057523535084065932004339e+1, -0.60196695231264120758267380846e+2,
     0.84320405506677161018159903784e+2, 0.11992291136182789328035130030e+2},
    {-0.25693933462703749003312586129e+2, 0.0, 0.0, 0.0, 0.0, -0.15418974869023643374053993627e+3,
     -0.23152937917604549567536039109e+3, 0.35763911791061412378285349910e+3,
     0.93405324183624310003907691704e+2, -0.37458323136451633156875139351e+2,
     0.10409964950896230045147246184e+3, 0.29840293426660503123344363579e+2,
     -0.43533456590011143754432175058e+2, 0.96324553959188282948394950600e+2,
     -0.39177261675615439165231486172e+2, -0.14972683625798562581422125276e+3}};
}  // namespace dop853

/// Dormand-Prince 8(5,3) ([HNW] II.5, Hairer's DOP853): 12 stages, local extrapolation, FSAL
/// (12 right-hand sides per accepted step, 11 per rejected trial).
///  * Error: Hairer's combination of the 5th-order estimate E5 = h sum(e5_i k_i) and the
///    3rd-order estimate E3 = h (sum(b_i k_i) - bhh_1 k_1 - bhh_2 k_9 - bhh_3 k_12), both scaled
///    by sc = atol + rtol * max(|y0|, |y1|): err = |E5|^2 / sqrt(n (|E5|^2 + 0.01 |E3|^2)) with
///    |.|^2 the sums of squares -- an estimate of the 8th-order error that stays reliable when h
///    is large.
///  * Step-size control as in DOP853 (its defaults): h_new = h * clamp(0.9 err^(-1/8), 1/3, 6),
///    no growth right after a rejection (DOP853's default beta = 0: no PI memory).
///  * A non-finite trial state, error or f(t + h, y1) counts as a rejection and shrinks h by 1/3.
///  * Dense output: DOP853's 7th-order continuous extension (CONTD8). It needs three more
///    right-hand sides, evaluated only for the steps whose dense output (or derivative bound) is
///    asked for, on the first request after the step (event scans, t_eval rows, record-only
///    events) -- with the system's input held as during the step, which integrate() guarantees
///    (it asks before begin_step). Should an extra stage be non-finite, that step's dense output
///    is the cubic Hermite interpolant of its end points instead.
///  * Automatic initial step: [HNW] II.4 (Hairer's HINIT with order 8).
class Dop853 : public EmbeddedRungeKutta<Dop853, 13> {
  using Base = EmbeddedRungeKutta<Dop853, 13>;
  friend Base;

 public:
  static constexpr int order = 8;
  static constexpr const char* name = "DOP853";
  // Step-size controller (Hairer's DOP853 defaults: safety 0.9, h_new/h in [0.333, 6], beta 0).
  static constexpr double kAlpha = 1.0 / 8.0, kBeta = 0.0, kSafety = 0.9;
  static constexpr double kFacMin = 0.333, kFacMax = 6.0;

  /// Recompute the last step exactly from (t_prev, x_prev) to t_target in (t_prev, t], with the
  /// same held input (full 8th order). Returns false if not finite.
  template <class System>
  bool restep_to(System& sys, double t_target) {
    bind(sys);
    const double h = t_target - t_prev_;
    advance(sys, t_prev_, x_prev_, h);  // k_[0] still holds f(t_prev, x_prev)
    sys.rhs(t_target, stage_, k_[12]);
    ++n_rhs_;
    accept_state(h, t_target);
    return detail::all_finite(x_) && detail::all_finite(k_[12]);
  }

  /// 7th-order dense output on [t_prev, t] (extrapolates outside), Hairer's CONTD8. The first
  /// call after a step evaluates the three extra stages.
  void dense(double t, StateVector& out) const {
    if (h_ == 0.0) {
      out = x_;
      return;
    }
    prepare_dense();
    const auto& r = dense_coeff_;
    const double s = (t - t_prev_) / h_, s1 = 1.0 - s;
    out.noalias() =
        x_prev_ +
        s * (r[0] + s1 * (r[1] + s * (r[2] + s1 * (r[3] + s * (r[4] + s1 * (r[5] + s * r[6]))))));
  }

  /// Bounds of |p_m'(s)| on [0, 1] for the CONTD8 basis p = s, s s1, s^2 s1, s^2 s1^2, s^3 s1^2,
  /// s^3 s1^3, s^4 s1^3 (s1 = 1 - s): 1, 1, 1, sqrt(3)/9 < 0.193, 0.1356 < 0.136, 0.0537 < 0.054,
  /// 0.0336 < 0.034 (tests/cpp/test_dop853.cpp checks them).
  static constexpr std::array<double, 7> kDenseSlopeBounds = {1.0, 1.0, 1.0, 0.193, 0.136, 0.054, 0.034};

  /// A bound on |d/dt dense(t)_j| over the last step: dense = x_prev + sum_m r_m p_m(s), so
  /// sum_m kDenseSlopeBounds[m] |r_m| / h (up to round-off).
  double derivative_bound(int j) const {
    if (h_ == 0.0) return 0.0;
    prepare_dense();
    double sum = 0.0;
    for (int m = 0; m < 7; ++m) sum += kDenseSlopeBounds[m] * std::abs(dense_coeff_[m][j]);
    return sum / std::abs(h_);
  }

 private:
  /// Weights of stage row I (I = 12: the solution's b) as a compile-time function of j.
  template <int I>
  struct RowA {
    static constexpr double at(std::size_t j) { return dop853::a[I][j]; }
  };
  struct RowE5 {
    static constexpr double at(std::size_t j) { return dop853::e5[j]; }
  };
  template <int R>
  struct RowD {
    static constexpr double at(std::size_t j) { return dop853::d[R][j]; }
  };

  /// sum_j W::at(j) k_j[e] over the stages j of the sequence, zero weights skipped at compile
  /// time (k: the 16 stage vectors' data).
  template <class W, std::size_t J>
  static void add_term(double& acc, const double* const* k, int e) {
    if constexpr (W::at(J) != 0.0) acc += W::at(J) * k[J][e];
  }
  template <class W, std::size_t... J>
  static double weighted(const double* const* k, int e, std::index_sequence<J...>) {
    double acc = 0.0;
    (add_term<W, J>(acc, k, e), ...);
    return acc;
  }

  /// The 16 stage vectors' data (k_ then k_dense_); rebuilt per use: a copied stepper must not
  /// point into the original.
  std::array<const double*, 16> stage_data() const {
    std::array<const double*, 16> k{};
    for (int j = 0; j < 13; ++j) k[j] = k_[j].data();
    for (int j = 0; j < 3; ++j) k[13 + j] = k_dense_[j].data();
    return k;
  }

  /// stage_ = y0 + h sum_{j < I} a[I][j] k_j.
  template <int I>
  void stage_point(const StateVector& y0, double h) const {
    const auto k = stage_data();
    const int n = static_cast<int>(y0.size());
    for (int e = 0; e < n; ++e)
      stage_[e] = y0[e] + h * weighted<RowA<I>>(k.data(), e, std::make_index_sequence<I>{});
  }

  template <class System>
  static void call_rhs(void* sys, double t, const StateVector& x, StateVector& dxdt) {
    static_cast<System*>(sys)->rhs(t, x, dxdt);
  }
  /// Remembers the system for the dense output's extra stages (two stores, no allocation).
  template <class System>
  void bind(System& sys) {
    system_ = static_cast<void*>(&sys);
    rhs_ = &call_rhs<System>;
  }

  /// Stages 1..11 from (t0, y0) with step h, k_[0] = f(t0, y0) given; increment_ = sum b_i k_i
  /// and y1 = y0 + h increment_ -> stage_.
  template <class System>
  void advance(System& sys, double t0, const StateVector& y0, double h) {
    using dop853::c;
    stage_point<1>(y0, h);
    sys.rhs(t0 + c[1] * h, stage_, k_[1]);
    stage_point<2>(y0, h);
    sys.rhs(t0 + c[2] * h, stage_, k_[2]);
    stage_point<3>(y0, h);
    sys.rhs(t0 + c[3] * h, stage_, k_[3]);
    stage_point<4>(y0, h);
    sys.rhs(t0 + c[4] * h, stage_, k_[4]);
    stage_point<5>(y0, h);
    sys.rhs(t0 + c[5] * h, stage_, k_[5]);
    stage_point<6>(y0, h);
    sys.rhs(t0 + c[6] * h, stage_, k_[6]);
    stage_point<7>(y0, h);
    sys.rhs(t0 + c[7] * h, stage_, k_[7]);
    stage_point<8>(y0, h);
    sys.rhs(t0 + c[8] * h, stage_, k_[8]);
    stage_point<9>(y0, h);
    sys.rhs(t0 + c[9] * h, stage_, k_[9]);
    stage_point<10>(y0, h);
    sys.rhs(t0 + c[10] * h, stage_, k_[10]);
    stage_point<11>(y0, h);
    sys.rhs(t0 + h, stage_, k_[11]);
    n_rhs_ += 11;
    const auto k = stage_data();
    const int n = static_cast<int>(y0.size());
    for (int e = 0; e < n; ++e) {
      increment_[e] = weighted<RowA<12>>(k.data(), e, std::make_index_sequence<12>{});
      stage_[e] = y0[e] + h * increment_[e];
    }
  }

  /// DOP853's error norm (x_ = y0, stage_ = y1, increment_ = sum b_i k_i).
  double error_norm(double h) const {
    const auto k = stage_data();
    const int n = static_cast<int>(x_.size());
    if (n == 0) return 0.0;
    double err5 = 0.0, err3 = 0.0;
    for (int e = 0; e < n; ++e) {
      const double sc = opts_.atol + opts_.rtol * std::max(std::abs(x_[e]), std::abs(stage_[e]));
      const double e3 = increment_[e] - dop853::bhh[0] * k[0][e] - dop853::bhh[1] * k[8][e] -
                        dop853::bhh[2] * k[11][e];
      const double e5 = weighted<RowE5>(k.data(), e, std::make_index_sequence<12>{});
      err3 += (e3 / sc) * (e3 / sc);
      err5 += (e5 / sc) * (e5 / sc);
    }
    double denominator = err5 + 0.01 * err3;
    if (denominator <= 0.0) denominator = 1.0;
    return std::abs(h) * err5 * std::sqrt(1.0 / (static_cast<double>(n) * denominator));
  }

  /// x_ <- y1 (k_[12] = f(t_new, y1) already evaluated); the dense output is built on demand.
  void accept_state(double h, double t_new) {
    t_ = t_new;
    x_ = stage_;
    h_ = h;
    fsal_ = Fsal::InLastStage;
    dense_ready_ = false;
  }

  /// The three extra stages and the CONTD8 coefficients r0..r6 of the last step, once per step.
  void prepare_dense() const {
    if (dense_ready_) return;
    dense_ready_ = true;
    using dop853::c;
    const double h = h_;
    stage_point<13>(x_prev_, h);
    rhs_(system_, t_prev_ + c[13] * h, stage_, k_dense_[0]);
    stage_point<14>(x_prev_, h);
    rhs_(system_, t_prev_ + c[14] * h, stage_, k_dense_[1]);
    stage_point<15>(x_prev_, h);
    rhs_(system_, t_prev_ + c[15] * h, stage_, k_dense_[2]);
    n_rhs_ += 3;
    const bool extra_finite = detail::all_finite(k_dense_[0]) && detail::all_finite(k_dense_[1]) &&
                              detail::all_finite(k_dense_[2]);
    auto& r = dense_coeff_;
    r[0] = x_ - x_prev_;
    r[1] = h * k_[0] - r[0];
    r[2] = r[0] - h * k_[12] - r[1];
    const auto k = stage_data();
    const int n = static_cast<int>(x_.size());
    for (int e = 0; e < n; ++e) {
      if (!extra_finite) {
        r[3][e] = r[4][e] = r[5][e] = r[6][e] = 0.0;  // the cubic Hermite interpolant
        continue;
      }
      r[3][e] = h * weighted<RowD<0>>(k.data(), e, std::make_index_sequence<16>{});
      r[4][e] = h * weighted<RowD<1>>(k.data(), e, std::make_index_sequence<16>{});
      r[5][e] = h * weighted<RowD<2>>(k.data(), e, std::make_index_sequence<16>{});
      r[6][e] = h * weighted<RowD<3>>(k.data(), e, std::make_index_sequence<16>{});
    }
  }

  void resize_stages(int n) {
    for (auto& k : k_dense_) k.setZero(n);
    for (auto& r : dense_coeff_) r.setZero(n);
    increment_.setZero(n);
  }
  void restart_dense() { dense_ready_ = false; }
  /// f(t + h, y1) of an accepted trial: the FSAL stage and the dense output's.
  template <class System>
  bool complete_trial(System& sys, double t_new) {
    sys.rhs(t_new, stage_, k_[12]);
    ++n_rhs_;
    return detail::all_finite(k_[12]);
  }

  StateVector increment_;  ///< sum b_i k_i of the last trial; k_: stages 0..11 and f(t + h, y1)
  // The dense output, built on the first request after a step (dense() is const for callers).
  mutable std::array<StateVector, 3> k_dense_;
  mutable std::array<StateVector, 7> dense_coeff_;
  mutable bool dense_ready_ = false;
  void* system_ = nullptr;
  void (*rhs_)(void*, double, const StateVector&, StateVector&) = nullptr;
};

// ----------------------------------------------------------------------------------------------
// Driver
// ----------------------------------------------------------------------------------------------

namespace detail {

/// Direction of a crossing of g over (a, b]: +1 rising, -1 falling, 0 none or not `wanted`.
/// A value exactly 0 at a does not count (a root at b is found in (a, b] and then not again).
inline int crossing(double g_a, double g_b, int wanted) {
  int dir = 0;
  if (g_a < 0.0 && g_b >= 0.0) dir = +1;
  if (g_a > 0.0 && g_b <= 0.0) dir = -1;
  return (wanted == 0 || wanted == dir) ? dir : 0;
}

/// Illinois (modified regula falsi) on g over a bracket with a sign change: g(lo) != 0 and g(hi)
/// of the other sign (or 0). Returns the right end of a bracket of width <= tol, i.e. a time
/// on the post-crossing side. Falls back to bisection if the Illinois steps stall.
template <class G>
double bracket_root(G&& g, double lo, double g_lo, double hi, double g_hi, double tol) {
  int retained = 0;  // +1: hi moved last, -1: lo moved last
  for (int iter = 0; iter < 400 && g_hi != 0.0; ++iter) {
    const double width_tol = std::max(tol, 4.0 * std::numeric_limits<double>::epsilon() *
                                               std::max(std::abs(lo), std::abs(hi)));
    if (hi - lo <= width_tol) break;
    double tm = (iter < 60) ? hi - g_hi * (hi - lo) / (g_hi - g_lo) : 0.5 * (lo + hi);
    if (!(tm > lo && tm < hi)) tm = 0.5 * (lo + hi);
    if (!(tm > lo && tm < hi)) break;  // no representable interior point left
    const double g_m = g(tm);
    if (g_m == 0.0) return tm;
    if ((g_m > 0.0) == (g_hi > 0.0)) {
      hi = tm;
      g_hi = g_m;
      if (retained == +1) g_lo *= 0.5;  // lo kept twice: halve its weight (Illinois)
      retained = +1;
    } else {
      lo = tm;
      g_lo = g_m;
      if (retained == -1) g_hi *= 0.5;
      retained = -1;
    }
  }
  return hi;
}

using EventValues = std::array<double, kMaxEvents>;

struct EventCandidate {
  int index;
  int direction;
  double t;  ///< post-crossing end of the located bracket
};

enum class StepEnd { Continue, Restarted, Terminal, StoppedBySystem };

/// Event detection and handling after each accepted step (the state of the scan between steps:
/// g at the last accepted point, and the guard against re-finding a root after a restart).
template <class Stepper, class System>
class EventMonitor {
 public:
  EventMonitor(Stepper& stepper, System& sys, const StepperOptions& opts)
      : stepper_(stepper), sys_(sys), opts_(opts), n_events_(sys.num_events()) {}

  void start(double t, const StateVector& x) {
    if (n_events_ > 0) sys_.event_values(t, x, g_prev_.data());
  }

  /// Scans [t_prev, t] of the step just accepted, fires events in time order, calls on_step for
  /// the (possibly cut) step. On a cut, the stepper has been restarted at the event.
  StepEnd after_step() {
    if (n_events_ > 0) {
      const double ta = stepper_.t_prev(), tb = stepper_.t();
      EventValues g_end;
      sys_.event_values(tb, stepper_.x(), g_end.data());
      if (!no_crossing_possible(tb - ta, g_end)) {
        ++n_scans_;
        const int m = opts_.event_interior_checks;
        double a = ta;
        EventValues g_a = g_prev_, g_b;
        for (int j = 1; j <= m + 1; ++j) {
          const double b = (j == m + 1) ? tb : ta + (tb - ta) * j / (m + 1);
          if (j == m + 1) {
            g_b = g_end;
          } else {
            stepper_.dense(b, x_dense_);
            sys_.event_values(b, x_dense_, g_b.data());
          }
          const StepEnd end = fire_events_in(a, g_a, b, g_b);
          if (end != StepEnd::Continue) return end;
          a = b;
          g_a = g_b;
        }
      }
      g_prev_ = g_end;
      if (tb > guard_until_) guard_event_ = -1;
    }
    return sys_.on_step(stepper_) ? StepEnd::Continue : StepEnd::StoppedBySystem;
  }

  int last_event() const { return last_event_; }
  long n_scans() const { return n_scans_; }

 private:
  /// The shortcut of integrate(): true if, for every event, g has the same strict sign at both
  /// ends and |g(t_prev)| + |g(t)| > 2 R h. Since |dg/dt| <= R along the dense output, g there
  /// stays above (|g_a| + |g_b| - R h) / 2 > R h / 2 > 0 in magnitude: no check point of the
  /// full scan can see a sign change, so skipping it changes nothing.
  bool no_crossing_possible(double h, const EventValues& g_end) {
    if (!opts_.event_scan_shortcut) return false;
    EventValues rate;
    if (!sys_.event_rate_bounds(stepper_, rate.data())) return false;
    for (int i = 0; i < n_events_; ++i) {
      const double ga = g_prev_[i], gb = g_end[i];
      if (!((ga > 0.0 && gb > 0.0) || (ga < 0.0 && gb < 0.0))) return false;
      if (!(std::abs(ga) + std::abs(gb) > 2.0 * rate[i] * h)) return false;  // NaN: scan
    }
    return true;
  }

  /// Locates every crossing in (a, b] on the dense output, then handles them in time order.
  StepEnd fire_events_in(double a, const EventValues& g_a, double b, const EventValues& g_b) {
    std::array<EventCandidate, kMaxEvents> found{};
    int n_found = 0;
    for (int i = 0; i < n_events_; ++i) {
      const int dir = crossing(g_a[i], g_b[i], sys_.event_direction(i));
      if (dir == 0) continue;
      auto g_dense = [&](double tau) {
        stepper_.dense(tau, x_dense_);
        sys_.event_values(tau, x_dense_, g_tmp_.data());
        return g_tmp_[i];
      };
      const double t_root = bracket_root(g_dense, a, g_a[i], b, g_b[i], opts_.event_tol);
      if (i == guard_event_ && t_root <= guard_until_) continue;  // the root we restarted at
      found[n_found++] = {i, dir, t_root};
    }
    std::sort(found.begin(), found.begin() + n_found,
              [](const EventCandidate& p, const EventCandidate& q) { return p.t < q.t; });
    for (int k = 0; k < n_found; ++k) {
      const StepEnd end = fire(found[k], b, g_b[found[k].index]);
      if (end != StepEnd::Continue) return end;
    }
    return StepEnd::Continue;
  }

  /// Re-steps exactly to the event, lets the system react, and either restores the full step
  /// (Continue) or cuts the step there and restarts (Restart / Stop).
  StepEnd fire(const EventCandidate& ev, double b, double g_b) {
    const double t_full = stepper_.t();
    double t_event = ev.t;
    bool jumped;
    EventAction action;
    if (sys_.event_is_record_only(ev.index, ev.direction)) {
      // Record only: the dense output at the located time (on the post-crossing side of the
      // interpolated g), no re-step, the step stays as it is.
      if (t_event < t_full) {
        stepper_.dense(t_event, x_event_);
      } else {
        x_event_ = stepper_.x();
      }
      action = sys_.on_event(ev.index, t_event, x_event_, ev.direction);
      if (action == EventAction::Continue) return StepEnd::Continue;
      if (t_event < t_full) stepper_.restep_to(sys_, t_event);  // not what it declared: cut
      jumped = true;  // the state is the interpolant's: re-select the step
    } else {
      const Stepper full_step = stepper_;  // restored if the step is not cut (no heap)
      if (t_event < t_full) {
        stepper_.restep_to(sys_, t_event);
        t_event = refine_on_exact_steps(ev, b, g_b, full_step);
      }
      x_event_ = stepper_.x();
      action = sys_.on_event(ev.index, t_event, x_event_, ev.direction);
      if (action == EventAction::Continue) {
        const long n_rhs = stepper_.n_rhs();  // the re-steps' evaluations count
        stepper_ = full_step;
        stepper_.set_n_rhs(n_rhs);
        return StepEnd::Continue;
      }
      jumped = !(x_event_ == stepper_.x());
    }
    const bool keep_going = sys_.on_step(stepper_);  // the cut step [t_prev, t_event]
    stepper_.restart(t_event, x_event_, /*keep_step=*/!jumped);
    last_event_ = ev.index;
    guard_event_ = ev.index;
    guard_until_ = t_event + 4.0 * opts_.event_tol +
                   16.0 * std::numeric_limits<double>::epsilon() * std::abs(t_event);
    sys_.event_values(t_event, x_event_, g_prev_.data());
    if (action == EventAction::Stop) return StepEnd::Terminal;
    return keep_going ? StepEnd::Restarted : StepEnd::StoppedBySystem;
  }

  /// The interpolant's root can sit a hair (its error / |g'|) before the exact crossing, which
  /// would leave the re-stepped state on the pre-crossing side and make the event fire again
  /// right after a restart. If so, locate the crossing again, evaluating g on exact re-steps.
  double refine_on_exact_steps(const EventCandidate& ev, double b, double g_b_dense,
                               const Stepper& full_step) {
    const int i = ev.index;
    const double t_event = stepper_.t();
    const double g_event = exact_g(i);
    const bool post_side = ev.direction > 0 ? g_event >= 0.0 : g_event <= 0.0;
    if (post_side) return t_event;
    double g_b = g_b_dense;
    if (b < full_step.t()) {
      stepper_.restep_to(sys_, b);
      g_b = exact_g(i);
    } else {
      sys_.event_values(b, full_step.x(), g_tmp_.data());
      g_b = g_tmp_[i];
    }
    const bool b_post_side = ev.direction > 0 ? g_b >= 0.0 : g_b <= 0.0;
    double t_refined = t_event;
    if (b_post_side) {
      auto g_exact = [&](double tau) {
        stepper_.restep_to(sys_, tau);
        return exact_g(i);
      };
      t_refined = bracket_root(g_exact, t_event, g_event, b, g_b, opts_.event_tol);
    }
    stepper_.restep_to(sys_, t_refined);
    return t_refined;
  }

  double exact_g(int i) {
    sys_.event_values(stepper_.t(), stepper_.x(), g_tmp_.data());
    return g_tmp_[i];
  }

  Stepper& stepper_;
  System& sys_;
  const StepperOptions& opts_;
  const int n_events_;
  EventValues g_prev_{}, g_tmp_{};
  StateVector x_dense_, x_event_;
  long n_scans_ = 0;
  int guard_event_ = -1;
  double guard_until_ = -std::numeric_limits<double>::infinity();
  int last_event_ = -1;
};

/// True if System does not redefine SystemBase::begin_step (so it holds no input). Systems whose
/// begin_step cannot be named unambiguously (overloads, templates) count as redefining it.
template <class System, class = void>
struct uses_default_begin_step : std::false_type {};
template <class System>
struct uses_default_begin_step<
    System, std::enable_if_t<std::is_same_v<decltype(&System::begin_step),
                                            void (SystemBase::*)(double, const StateVector&)>>>
    : std::true_type {};

/// Calls sys.begin_step(t, x); returns whether the held input may have changed: the system's
/// own answer if its begin_step returns bool, false for SystemBase's no-op, true otherwise.
/// Always inlined: Integration::advance calls it from two places (its loop and a resumption),
/// and out of line it would cost every step a call (measured: +0.8 % instructions per RK4 step
/// of the closed loop).
template <class System>
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline bool call_begin_step(System& sys, double t, const StateVector& x) {
  if constexpr (std::is_same_v<decltype(sys.begin_step(t, x)), bool>) {
    return sys.begin_step(t, x);
  } else {
    sys.begin_step(t, x);
    return !uses_default_begin_step<System>::value;
  }
}

template <class System>
void validate_problem(const System& sys, double t0, const StateVector& x0, double t_end) {
  const int n = sys.dim();
  if (n < 0 || n > kMaxStateDim)
    throw std::invalid_argument("integrate: dim() = " + std::to_string(n) + " not in [0, " +
                                std::to_string(kMaxStateDim) + "]");
  if (x0.size() != n)
    throw std::invalid_argument("integrate: x0 has size " + std::to_string(x0.size()) +
                                " but dim() = " + std::to_string(n));
  if (sys.num_events() < 0 || sys.num_events() > kMaxEvents)
    throw std::invalid_argument("integrate: num_events() = " + std::to_string(sys.num_events()) +
                                " not in [0, " + std::to_string(kMaxEvents) + "]");
  if (!std::isfinite(t0) || std::isnan(t_end) || t_end < t0)
    throw std::invalid_argument(
        "integrate: need a finite t0 <= t_end (forward integration; t_end may be +inf)");
  if (!x0.allFinite()) throw std::invalid_argument("integrate: x0 is not finite");
}

template <class... Args>
std::string format_message(const char* fmt, Args... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

}  // namespace detail

/// Accepted steps between two Interrupt::check() calls of integrate() (a DOPRI5 closed-loop
/// step is ~1 us, with a Python right-hand side ~50 us: well under the 0.1 s poll budget).
inline constexpr int kInterruptCheckSteps = 64;

/// One integration of sys from (t0, x0) to t_end that can be advanced in pieces: start(), then
/// advance(t_pause) as often as wanted, until it returns true (the run ended: result()). A pause
/// falls between two iterations of the loop -- after a step's events and on_step, before the
/// next begin_step -- so the stepper, the event scan and the system carry over untouched: the
/// same steps are taken whether the run is advanced in one call or in many (integrate() is
/// start() + advance(inf)). The system may change what next_breakpoint() and begin_step() see
/// between two advance() calls (e.g. an input held from the pause on): both are consulted
/// afresh when the run resumes.
template <class Stepper, class System>
class Integration {
 public:
  Integration(Stepper& stepper, System& sys, const StepperOptions& opts)
      : stepper_(stepper), sys_(sys), opts_(opts), events_(stepper, sys, opts_) {}
  Integration(const Integration&) = delete;
  Integration& operator=(const Integration&) = delete;

  void start(double t0, const StateVector& x0, double t_end) {
    opts_.validate();
    detail::validate_problem(sys_, t0, x0, t_end);
    t_end_ = t_end;
    stepper_.reset(sys_, t0, x0, opts_);
    stepper_.set_interval(t0, t_end);
    events_.start(t0, x0);
    first_begin_ = true;
    until_interrupt_check_ = 0;
    done_ = false;
    result_ = IntegrationResult{};
  }

  /// Polled every kInterruptCheckSteps accepted steps from now on (nullptr: never).
  void set_interrupt(Interrupt* interrupt) { opts_.interrupt = interrupt; }

  /// Integrates until the run ends (returns true; result() says how) or until a step ends at
  /// t >= t_pause (returns false: paused there, the stepper at that accepted point).
  bool advance(double t_pause) {
    if (done_) return true;
    // The loop's state in locals (registers), saved to the members only when it pauses.
    Stepper& stepper = stepper_;
    System& sys = sys_;
    const double t_end = t_end_;
    Interrupt* const interrupt = opts_.interrupt;
    const long max_steps = opts_.max_steps;
    if (first_begin_) {
      first_begin_ = false;
      detail::call_begin_step(sys, stepper.t(), stepper.x());  // the first stage is evaluated after this anyway
    } else if (stepper.t() < t_end && detail::call_begin_step(sys, stepper.t(), stepper.x())) {
      stepper.input_changed();  // DOPRI5's FSAL stage was computed with the old input
    }
    double breakpoint = sys.next_breakpoint(stepper.t());
    int until_interrupt_check = until_interrupt_check_;
    while (stepper.t() < t_end) {
      if (interrupt != nullptr && --until_interrupt_check <= 0) {
        until_interrupt_check = kInterruptCheckSteps;
        if (interrupt->check())
          return finish(IntegrationStatus::Interrupted,
                        detail::format_message("%s: interrupted at t = %.17g", Stepper::name, stepper.t()));
      }
      if (stepper.n_steps() >= max_steps)
        return finish(IntegrationStatus::MaxStepsExceeded,
                      detail::format_message("%s: max_steps = %.0f reached at t = %.17g", Stepper::name,
                                             double(max_steps), stepper.t()));
      const double t_limit = (breakpoint > stepper.t() && breakpoint < t_end) ? breakpoint : t_end;
      const IntegrationStatus status = stepper.step(sys, t_limit);
      if (status == IntegrationStatus::Stalled)
        return finish(status,
                      detail::format_message(
                          "%s: stalled at t = %.17g: %.0f consecutive steps below %.3g * max(|t|, "
                          "t_end - t0) (last %.3g s; chattering, a discontinuous right-hand side "
                          "or a blow-up?)",
                          Stepper::name, stepper.t(), double(opts_.stall_steps), opts_.stall_step_rel,
                          stepper.h_failed()));
      if (status != IntegrationStatus::Success) {
        const char* fmt =
            status == IntegrationStatus::NonFiniteState
                ? (stepper.h_failed() == 0.0
                       ? "%s: the right-hand side is not finite at t = %.17g (non-finite "
                         "derivative of a finite state: overflow or an undefined input?)"
                       : "%s: non-finite state or derivative at t = %.17g; step size shrunk to %.3g "
                         "(solution blowing up?)")
                : "%s: step size below h_min * max(1, |t|) at t = %.17g (%.3g s; blow-up, "
                  "stiffness or a discontinuous right-hand side?)";
        return finish(status, detail::format_message(fmt, Stepper::name, stepper.t(), stepper.h_failed()));
      }
      if (!detail::all_finite(stepper.x()))
        return finish(IntegrationStatus::NonFiniteState,
                      detail::format_message("%s: non-finite state after the step %.3g to "
                                             "t = %.17g (solution blowing up? reduce dt)",
                                             Stepper::name, stepper.t() - stepper.t_prev(), stepper.t()));
      switch (events_.after_step()) {
        case detail::StepEnd::Terminal:
          return finish(IntegrationStatus::TerminalEvent,
                        detail::format_message("%s: terminal event %.0f at t = %.17g", Stepper::name,
                                               double(events_.last_event()), stepper.t()));
        case detail::StepEnd::StoppedBySystem:
          return finish(IntegrationStatus::StoppedBySystem,
                        detail::format_message("%s: stopped by the system (on_step) at t = %.17g",
                                               Stepper::name, stepper.t()));
        case detail::StepEnd::Continue:
        case detail::StepEnd::Restarted: break;
      }
      if (stepper.t() < t_end) {
        if (stepper.t() >= t_pause) {  // paused before begin_step: the next advance() calls it
          until_interrupt_check_ = until_interrupt_check;
          return false;
        }
        if (detail::call_begin_step(sys, stepper.t(), stepper.x()))
          stepper.input_changed();  // DOPRI5's FSAL stage was computed with the old input
      }
      breakpoint = sys.next_breakpoint(stepper.t());
    }
    return finish(IntegrationStatus::Success, std::string());
  }

  bool done() const { return done_; }
  /// The counters so far; once done(), how the run ended.
  IntegrationResult result() const {
    if (done_) return result_;
    IntegrationResult r;
    r.t = stepper_.t();
    r.n_steps = stepper_.n_steps();
    r.n_rejected = stepper_.n_rejected();
    r.n_rhs = stepper_.n_rhs();
    r.n_event_scans = events_.n_scans();
    return r;
  }
  IntegrationResult take_result() { return std::move(result_); }

 private:
  bool finish(IntegrationStatus status, std::string message) {
    result_.status = status;
    result_.t = stepper_.t();
    result_.n_steps = stepper_.n_steps();
    result_.n_rejected = stepper_.n_rejected();
    result_.n_rhs = stepper_.n_rhs();
    result_.n_event_scans = events_.n_scans();
    result_.message = std::move(message);
    done_ = true;
    return true;
  }

  Stepper& stepper_;
  System& sys_;
  StepperOptions opts_;
  detail::EventMonitor<Stepper, System> events_;
  double t_end_ = 0.0;
  bool first_begin_ = true, done_ = false;
  int until_interrupt_check_ = 0;
  IntegrationResult result_;
};

/// Integrates sys from (t0, x0) to t_end with `stepper` (Rk4, Dopri5 or Dop853).
///
/// Each step goes towards min(t_end, next breakpoint) and lands on it exactly. After each
/// accepted step the event functions are checked for sign changes at t_prev, at
/// opts.event_interior_checks equally spaced interior points of the dense output, and at t
/// (so two crossings in one step are found if a check point separates them), honouring
/// event_direction(i). Each crossing is located to opts.event_tol with the Illinois method on
/// the dense output, the step is re-stepped exactly to the post-crossing end of that bracket,
/// and on_event is called with that state (see SystemBase for the order of the calls). A
/// Restart/Stop cuts the step there; right after a restart, roots of the same event within a
/// few event_tol of it are ignored. Every accepted state is checked for finiteness. The run ends
/// early with Stalled (DOPRI5's stall detection, StepperOptions::stall_steps) or Interrupted
/// (opts.interrupt requested; checked every kInterruptCheckSteps accepted steps).
///
/// Shortcuts (optional System hooks, see SystemBase; docs/integrators.md):
///  * event_rate_bounds: the interior checks of a step are skipped when, for every event, g has
///    the same strict sign at both ends and |g(t_prev)| + |g(t)| > 2 R h: |g| along the dense
///    output then stays above R h / 2 > 0, so the full scan could find nothing -- results are
///    identical (opts.event_scan_shortcut = false disables it).
///  * event_is_record_only: such an event is handed the dense output at the located time (the
///    interpolant's accuracy) instead of an exact re-step.
///  * a Restart that leaves the state unchanged keeps DOPRI5's step-size proposal (a jump
///    re-selects the starting step).
///
/// On return, stepper.t() / stepper.x() hold the final time and state (after a terminal
/// event's jump map, if any). Never allocates unless a message has to be written on exit.
template <class Stepper, class System>
IntegrationResult integrate(Stepper& stepper, System& sys, double t0, const StateVector& x0,
                            double t_end, const StepperOptions& opts) {
  Integration<Stepper, System> integration(stepper, sys, opts);
  integration.start(t0, x0, t_end);
  integration.advance(std::numeric_limits<double>::infinity());
  return integration.take_result();
}

// ----------------------------------------------------------------------------------------------
// Convenience: std::function-based system and a recording solve()
// ----------------------------------------------------------------------------------------------

/// A system built from std::function objects: for tests and the slow Python path only (the
/// std::function calls cost an indirection per evaluation; hot paths use a plain struct).
struct FunctionSystem : SystemBase {
  using RhsFunction = std::function<void(double t, const StateVector& x, StateVector& dxdt)>;
  using EventFunction = std::function<double(double t, const StateVector& x)>;
  using JumpFunction = std::function<void(double t, StateVector& x)>;

  struct Event {
    EventFunction g;
    int direction = 0;                               ///< +1 rising, -1 falling, 0 both
    EventAction action = EventAction::Continue;      ///< Stop = terminal
    int stop_at = 1;  ///< with action Stop: stop at this occurrence (earlier ones only record)
    JumpFunction jump;                               ///< optional jump map (Restart / Stop)
    bool record_only = false;  ///< declare it record-only (no jump): on_event then sees the
                               ///< dense output (SystemBase); a Stop still cuts the step there
    int occurrences = 0;       ///< crossings seen so far (counted by on_event)
  };

  FunctionSystem(int dim, RhsFunction f, std::vector<Event> event_list = {})
      : n(dim), rhs_function(std::move(f)), events(std::move(event_list)) {}

  int n;
  RhsFunction rhs_function;
  std::vector<Event> events;
  std::function<double(double t)> breakpoint_function;  ///< optional: next sample instant > t

  int dim() const { return n; }
  void rhs(double t, const StateVector& x, StateVector& dxdt) { rhs_function(t, x, dxdt); }
  int num_events() const { return static_cast<int>(events.size()); }
  void event_values(double t, const StateVector& x, double* g) const {
    for (std::size_t i = 0; i < events.size(); ++i) g[i] = events[i].g(t, x);
  }
  int event_direction(int i) const { return events[i].direction; }
  bool event_is_record_only(int i, int /*direction*/) const { return events[i].record_only; }
  double next_breakpoint(double t) const {
    return breakpoint_function ? breakpoint_function(t) : SystemBase::next_breakpoint(t);
  }
  EventAction on_event(int i, double t, StateVector& x, int /*direction*/) {
    Event& ev = events[i];
    ++ev.occurrences;
    if (ev.action == EventAction::Stop && ev.occurrences < ev.stop_at) return EventAction::Continue;
    if (ev.jump) ev.jump(t, x);
    return ev.action;
  }
};

struct EventRecord {
  int index;
  double t;
  StateVector x;  ///< state at the event, before any jump
  int direction;
};

/// Every accepted point (t0 first; after a jump a second point at the same t with the new
/// state), every event, and the result.
struct OdeSolution {
  std::vector<double> t;
  std::vector<StateVector> x;
  std::vector<EventRecord> events;
  IntegrationResult result;
};

namespace detail {

/// Forwards everything to the wrapped system and records steps and events into an OdeSolution.
template <class System>
struct RecordingSystem {
  System& inner;
  OdeSolution& out;

  int dim() const { return inner.dim(); }
  void rhs(double t, const StateVector& x, StateVector& dxdt) { inner.rhs(t, x, dxdt); }
  int num_events() const { return inner.num_events(); }
  void event_values(double t, const StateVector& x, double* g) const {
    inner.event_values(t, x, g);
  }
  int event_direction(int i) const { return inner.event_direction(i); }
  bool event_is_record_only(int i, int direction) const {
    return inner.event_is_record_only(i, direction);
  }
  template <class Stepper>
  bool event_rate_bounds(const Stepper& s, double* R) const {
    return inner.event_rate_bounds(s, R);
  }
  double next_breakpoint(double t) const { return inner.next_breakpoint(t); }
  bool begin_step(double t, const StateVector& x) {
    record_if_new(t, x);  // the post-jump state of a restart
    return call_begin_step(inner, t, x);
  }
  EventAction on_event(int i, double t, StateVector& x, int direction) {
    out.events.push_back({i, t, x, direction});
    return inner.on_event(i, t, x, direction);
  }
  template <class Stepper>
  bool on_step(const Stepper& s) {
    out.t.push_back(s.t());
    out.x.push_back(s.x());
    return inner.on_step(s);
  }
  void record_if_new(double t, const StateVector& x) {
    if (out.t.empty() || t != out.t.back() || x != out.x.back()) {
      out.t.push_back(t);
      out.x.push_back(x);
    }
  }
};

}  // namespace detail

/// integrate() that records every accepted step and event (allocates: not for hot loops).
template <class Stepper, class System>
OdeSolution solve(Stepper& stepper, System& sys, double t0, const StateVector& x0, double t_end,
                  const StepperOptions& opts) {
  OdeSolution sol;
  detail::RecordingSystem<System> recorder{sys, sol};
  sol.result = integrate(stepper, recorder, t0, x0, t_end, opts);
  if (!sol.t.empty()) recorder.record_if_new(stepper.t(), stepper.x());  // a terminal jump
  return sol;
}

/// solve() with a stepper of its own: solve<Dopri5>(sys, t0, x0, t_end, opts).
template <class Stepper, class System>
OdeSolution solve(System& sys, double t0, const StateVector& x0, double t_end,
                  const StepperOptions& opts) {
  Stepper stepper;
  return solve(stepper, sys, t0, x0, t_end, opts);
}

}  // namespace hsuv
