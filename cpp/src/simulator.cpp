#include "hsuv/simulator.hpp"

#include "hsuv/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#if defined(__GNUC__)
#define HSUV_FLATTEN __attribute__((flatten))  // law and plant inlined into one right-hand side
#else
#define HSUV_FLATTEN
#endif

namespace hsuv {

void SimulationOptions::validate() const {
  detail::require_positive("SimulationOptions.t_end", t_end);
  detail::require_positive("SimulationOptions.dt", dt);
  detail::require_positive("SimulationOptions.rtol", rtol);
  detail::require_positive("SimulationOptions.atol", atol);
  if (std::isnan(max_step) || !(max_step > 0.0)) detail::throw_invalid("SimulationOptions.max_step", "> 0", max_step);
  detail::require_non_negative("SimulationOptions.control_period", control_period);
  if (std::isinf(initial_elevator)) detail::throw_invalid("SimulationOptions.initial_elevator", "finite or NaN (NaN = the first command)", initial_elevator);
  if (control_hold != ControlHold::Auto && control_period > 0.0)
    throw std::invalid_argument("SimulationOptions.control_period > 0 needs control_hold = auto (a period is its own hold)");
  detail::require_non_negative("SimulationOptions.v_min", v_min);
  detail::require_positive("SimulationOptions.omega_max", omega_max);
  detail::require_positive("SimulationOptions.event_tol", event_tol);
  if (max_steps <= 0) detail::throw_invalid("SimulationOptions.max_steps", "> 0", static_cast<double>(max_steps));
  if (max_log_rows <= 0)
    detail::throw_invalid("SimulationOptions.max_log_rows", "> 0", static_cast<double>(max_log_rows));
  // A fixed-step run that cannot finish is refused before it starts (not after max_steps steps).
  if (integrator == IntegratorKind::Rk4 && t_end / dt > static_cast<double>(max_steps))
    detail::throw_invalid("SimulationOptions.dt", "such that t_end / dt <= max_steps = " + std::to_string(max_steps) +
                          " (t_end / dt = " + std::to_string(t_end / dt) + ")", dt);
  // Both integrators land on every sample instant of a control_period: a run needs at least
  // t_end / control_period steps.
  if (control_period > 0.0 && t_end / control_period > static_cast<double>(max_steps))
    detail::throw_invalid("SimulationOptions.control_period",
                          "such that t_end / control_period <= max_steps = " + std::to_string(max_steps) +
                              " (the integrator stops at every sample; t_end / control_period = " +
                              std::to_string(t_end / control_period) + ")",
                          control_period);
  // An adaptive integrator's steps are at most max_step and, without t_eval, each adds a log
  // row: a run needs at least t_end / max_step steps and rows. (How short the steps may stay is
  // bounded while running, by the stall detection.)
  if (integrator != IntegratorKind::Rk4) {
    const double h_max = std::min(max_step, t_end);
    const double min_steps = t_end / h_max;
    if (min_steps > static_cast<double>(max_steps))
      detail::throw_invalid("SimulationOptions.max_step",
                            "such that t_end / max_step <= max_steps = " + std::to_string(max_steps) +
                                " (t_end / max_step = " + std::to_string(min_steps) + ")",
                            max_step);
    if (log == LogMode::Full && t_eval.empty() && min_steps > static_cast<double>(max_log_rows))
      detail::throw_invalid("SimulationOptions.max_step",
                            "such that t_end / max_step <= max_log_rows = " + std::to_string(max_log_rows) +
                                " (one log row per step without t_eval; t_end / max_step = " +
                                std::to_string(min_steps) + ")",
                            max_step);
  }
  // Time resolution: near t_end adjacent doubles are t_end * 2^-52 apart, so a surface event
  // could not be located to event_tol beyond t_end = event_tol / 2^-52 (4504 s at 1e-12 s).
  const double t_resolvable = event_tol / std::numeric_limits<double>::epsilon();
  if (!(t_end <= t_resolvable)) {
    std::ostringstream bound;
    bound << "<= event_tol / 2^-52 = " << t_resolvable << " s (beyond it the time grid is coarser than event_tol = "
          << event_tol << " s; raise event_tol for longer runs)";
    detail::throw_invalid("SimulationOptions.t_end", bound.str(), t_end);
  }
  for (std::size_t i = 0; i < t_eval.size(); ++i) {
    const std::string f = "SimulationOptions.t_eval[" + std::to_string(i) + "]";
    detail::require_finite(f, t_eval[i]);
    if (t_eval[i] < 0.0 || t_eval[i] > t_end) detail::throw_invalid(f, "in [0, t_end]", t_eval[i]);
    if (i > 0 && !(t_eval[i] > t_eval[i - 1])) detail::throw_invalid(f, "strictly increasing", t_eval[i]);
  }
}

Simulator::Simulator(Model plant, std::shared_ptr<const Controller> controller, ReferenceModel reference,
                     Command command, Perturbation perturbation, SimulationOptions options)
    : plant_(std::move(plant)),
      controller_(std::move(controller)),
      reference_(reference),
      command_(std::move(command)),
      perturbation_(std::move(perturbation)),
      options_(std::move(options)) {
  if (!controller_) throw std::invalid_argument("Simulator.controller must not be None");
  reference_.validate();
  command_.validate();
  perturbation_.validate();
  options_.validate();
  metrics_.delta_max = plant_.vehicle().delta_max;
  if (8 + controller_->num_states() + 1 > kMaxStateDim)
    throw std::invalid_argument("Simulator.controller has too many states (max " + std::to_string(kMaxStateDim - 9) + ")");
}

void Simulator::set_metrics_settings(double settle_band, double settle_after) {
  MetricsSettings s = metrics_;
  s.settle_band = settle_band;
  s.settle_after = settle_after;
  s.validate();
  metrics_ = s;
}

std::vector<std::string> Simulator::columns() const {
  std::vector<std::string> c = {"t", "v", "alpha", "omega", "theta", "x0", "y0", "theta_c", "z1r",
                                "z2r", "e1", "e2", "s", "delta_e", "delta_e_cmd", "sigma", "regime", "lyapunov"};
  for (const auto& n : controller_->state_names()) c.push_back(n);
  return c;
}

namespace {

const char* event_name(int index, int direction) {
  static const char* rising[5] = {"nose_reaches_surface", "cb_crosses_surface", "tail_leaves_surface",
                                  "fins_reach_surface", "fins_leave_surface"};
  static const char* falling[5] = {"nose_submerges", "cb_reenters", "tail_reenters", "fins_submerge", "fins_reenter"};
  return direction > 0 ? rising[index] : falling[index];
}

/// The closed loop as an integrator System (see integrators.hpp for the concept). `Law` is the
/// controller's final class when it is one of the built-in model-based laws (its evaluate() is
/// then called by name and inlined: no virtual dispatch in the inner loop), else Controller.
template <class Law>
class ClosedLoopSystem : public SystemBase {
 public:
  static constexpr int kRef = 6;   // z1r, z2r
  static constexpr int kCtrl = 8;  // first controller state

  ClosedLoopSystem(const Simulator& sim, SimulationResult& result)
      : sim_(sim),
        plant_(sim.plant()),
        ctrl_(static_cast<const Law&>(sim.controller())),
        opt_(sim.options()),
        result_(result),
        n_ctrl_(ctrl_.num_states()),
        lag_(plant_.vehicle().actuator_tau > 0.0),
        act_(kCtrl + n_ctrl_),
        dim_(kCtrl + n_ctrl_ + (lag_ ? 1 : 0)),
        n_cols_(column::count + n_ctrl_),
        switch_model_(plant_.options().exit_model == ExitModel::Switch),
        delta_max_(plant_.vehicle().delta_max),
        rate_max_(plant_.vehicle().delta_rate_max),
        continuous_(opt_.continuous_control()),
        evaluate_in_rhs_(continuous_ || n_ctrl_ > 0),
        perturbed_(sim.perturbation().active()),
        pert_(perturbation_coefficients(sim.perturbation())),
        pert_structured_(sim.perturbation().structured()),
        metrics_only_(opt_.log == LogMode::MetricsOnly),
        metrics_(sim.metrics_settings()),
        law_commands_continuously_(continuous_),
        has_kinks_(std::isfinite(next_kink(-std::numeric_limits<double>::infinity()))) {
    const Diagnostics diagnostics = ctrl_.diagnostics();
    s_defined_ = diagnostics.s;
    lyapunov_defined_ = diagnostics.lyapunov;
    if (continuous_ && std::isfinite(rate_max_) && !lag_)
      throw std::invalid_argument(
          "VehicleParams.delta_rate_max needs a sampled control (control_hold step or a control_period) or actuator_tau > 0");
  }

  int dim() const { return dim_; }
  void initialise(double t0, StateVector& X) {
    regime_ = plant_.regime_at(t0, X.data());
    cache_valid_ = false;
    // The applied elevator starts at the first (saturated) command: no start-up transient.
    const double u = std::clamp(evaluate_at(t0, X).out.delta_cmd, -delta_max_, delta_max_);
    const double start = std::isnan(opt_.initial_elevator)
                             ? u
                             : std::clamp(opt_.initial_elevator, -delta_max_, delta_max_);
    // With a lag the state X[act_] is the elevator and held_ the sampled command; with a rate
    // limit alone held_ is the elevator and moves from `start` at the allowed rate.
    held_ = lag_ || !std::isfinite(rate_max_) ? u : start;
    if (lag_) X[act_] = start;
    last_sample_t_ = t0;
    next_sample_t_ = opt_.control_period > 0.0 ? t0 : std::numeric_limits<double>::infinity();
    sample_index_ = 0;
    t0_ = t0;
  }

  // --- System concept ---------------------------------------------------------------------------
  // Hot path. The body state's Kinematics (hypot, atan2, sincos) are computed once per
  // evaluation and shared by the law and the plant; the law's evaluation at an accepted point
  // (the sample, the log row and the first stage of the next step see the same (t, X)) is
  // computed once and reused (evaluate_at). No allocation, one virtual call per stage.
  HSUV_FLATTEN void rhs(double t, const StateVector& X, StateVector& dX) {
    double u_source = held_;
    const ControlInput* inp;
    ControlInput& fresh = stage_input_;  // a member: fill_control_input writes every field
    if (cache_hit(t, X)) {
      inp = &cache_.in;
      if (evaluate_in_rhs_) {
        std::copy(cache_.xc_dot, cache_.xc_dot + n_ctrl_, dX.data() + kCtrl);
        if (law_commands_continuously_) u_source = std::clamp(cache_.out.delta_cmd, -delta_max_, delta_max_);
      }
    } else {
      fill_control_input(t, X, fresh);
      inp = &fresh;
      if (evaluate_in_rhs_) {
        const ControlOutput out = law(fresh, X.data() + kCtrl, dX.data() + kCtrl);
        if (law_commands_continuously_) u_source = std::clamp(out.delta_cmd, -delta_max_, delta_max_);
      }
    }
    const ControlInput& in = *inp;
    double applied = u_source;
    if (lag_) {
      applied = X[act_];
      dX[act_] = std::clamp((u_source - applied) / plant_.vehicle().actuator_tau, -rate_max_, rate_max_);
    }
    PlantInput input;
    input.delta_e = applied;
    if (perturbed_) {
      const Immersion im = plant_.immersion_at(t, in.kin, regime_);
      const double r = plant_.medium(im).rho / plant_.environment().rho_water;
      input = perturbation_input(t, in.kin, r, applied);
    }
    plant_.body_derivatives(t, in.kin, input, regime_, dX.data());
    dX[kRef] = X[kRef + 1];
    dX[kRef + 1] = in.z2r_dot;
  }

  int num_events() const { return plant_.num_surface_events(); }
  void event_values(double t, const StateVector& X, double* g) const {
    const auto h = plant_.surface_heights(t, X.data());
    g[0] = h[0];
    g[1] = h[1];
    g[2] = h[2];
    if (plant_.has_fin_events()) {  // the strip model's fins: kinks of their wetted share
      const auto f = plant_.fin_heights(t, X.data());
      g[3] = f[0];
      g[4] = f[1];
    }
  }
  int event_direction(int) const { return 0; }

  /// The stepper's bounds of the dense output's |x0'|, |theta'| and |y0'| over the step bound the
  /// event rates (Model::surface_event_rates).
  template <class Stepper>
  bool event_rate_bounds(const Stepper& s, double* R) const {
    plant_.surface_event_rates(s.derivative_bound(4), s.derivative_bound(3), s.derivative_bound(5), R);
    return true;
  }

  /// The regime after event i in `direction`, or the current one if the event is no change.
  Regime regime_after(int i, int direction) const { return plant_.regime_after(regime_, i, direction); }
  /// Events that change no regime are only recorded (on_event returns Continue, X unchanged):
  /// with DOPRI5 (DOP853) the recorded state is then the 4th-order (7th-order) dense output (no
  /// re-step, 6 (12) right-hand sides saved per such event). RK4 keeps the exact re-step: its continuous extension is only
  /// 3rd order and the re-step costs 4 right-hand sides once per crossing.
  bool event_is_record_only(int i, int direction) const {
    return opt_.integrator != IntegratorKind::Rk4 && regime_after(i, direction) == regime_;
  }

  EventAction on_event(int i, double t, StateVector& X, int direction) {
    SurfaceEvent ev;
    ev.name = event_name(i, direction);
    ev.t = t;
    ev.direction = direction;
    ev.state = Model::to_public(X.head<6>());
    result_.events.push_back(ev);
    metrics_.event(i, direction, t, ev.state[0]);
    // The new regime takes effect after on_step has logged the rows of the cut step, which
    // belong to the old regime (the re-step to the event used the old regime too).
    const Regime next = regime_after(i, direction);
    if (next == regime_) return EventAction::Continue;
    if (switch_model_) plant_.apply_switch_jump(X.data(), next == Regime::Air);
    pending_regime_ = next;
    has_pending_regime_ = true;
    return EventAction::Restart;  // a kink of sigma (or the switch jump): never step across it
  }

  double next_breakpoint(double t) const {
    // infinity unless a command is held
    const double sampled = opt_.control_period <= 0.0 ? command_until_ : std::min(next_sample_after(t), command_until_);
    return has_kinks_ ? std::min(sampled, next_kink(t)) : sampled;
  }
  /// The next breakpoint of a piecewise-linear input table (thrust, command, elevator schedule):
  /// a kink of the right-hand side, so a landing point (a step across it would lose the
  /// integrator's order).
  double next_kink(double t) const {
    return std::min({plant_.vehicle().thrust.next_kink(t), sim_.command().next_kink(t), ctrl_.next_kink(t)});
  }

  // --- an external elevator command (Simulator::step(duration, elevator)) ------------------------
  /// From the next begin_step on, `command` [rad] replaces the law's command until `until` (a
  /// breakpoint: the run lands there). It is sampled at once (a new sample instant) and then
  /// wherever the law's command would be: saturated, rate-limited, through the actuator.
  void hold_command(double command, double until) {
    external_ = true;
    external_command_ = command;
    command_until_ = until;
    law_commands_continuously_ = false;
    if (continuous_) held_ = std::clamp(command, -delta_max_, delta_max_);
    force_sample_ = true;
    input_switched_ = true;
  }
  /// The law's command again (from the next begin_step on).
  void release_command() {
    if (!external_) return;
    external_ = false;
    command_until_ = std::numeric_limits<double>::infinity();
    law_commands_continuously_ = continuous_;
    input_switched_ = true;
  }

  /// Returns whether the held input changed (else DOPRI5 keeps its FSAL stage: with continuous
  /// control, or between the samples of a control period, nothing the right-hand side reads
  /// changes here). Inlined into the driver's loop (which calls it from two places, the loop
  /// and a resumption: out of line it would cost every step a call).
  HSUV_INLINE bool begin_step(double t, const StateVector& X) {
    const double held_before = held_;
    sample_if_due(t, X);
    if (opt_.t_eval.empty()) append_row(t, X, held_of(X));
    if (input_switched_) {  // an external command began or ended here
      input_switched_ = false;
      return true;
    }
    return !(held_ == held_before);
  }

  template <class Stepper>
  bool on_step(const Stepper& s) {
    const double t = s.t();
    if (!opt_.t_eval.empty()) {
      StateVector Xi(dim_);
      const double applied = held_;  // the hold over this step (lag: read from the state)
      while (next_eval_ < opt_.t_eval.size() && opt_.t_eval[next_eval_] <= t) {
        const double te = opt_.t_eval[next_eval_];
        if (te == t) {
          Xi = s.x();
        } else {
          s.dense(te, Xi);
        }
        append_row(te, Xi, lag_ ? Xi[act_] : applied);
        ++next_eval_;
      }
    }
    if (has_pending_regime_) {
      regime_ = pending_regime_;
      has_pending_regime_ = false;
      cache_valid_ = false;  // the law's input (regime, scheduled immersion) changed
    }
    const StateVector& X = s.x();
    const double v2 = X[0] * X[0] + X[1] * X[1];  // v < v_min <=> v^2 < v_min^2 (no overflow here)
    if (v2 < opt_.v_min * opt_.v_min) {
      const double v = std::sqrt(v2);
      std::ostringstream os;
      os << "speed fell to " << v << " m/s < v_min = " << opt_.v_min << " m/s at t = " << t
         << " s: eq. (1) is singular at v = 0 (the vehicle stalled)";
      stop_message_ = os.str();
      return false;
    }
    if (std::abs(X[2]) > opt_.omega_max) {
      std::ostringstream os;
      os << "|omega| = " << std::abs(X[2]) << " rad/s exceeded omega_max = " << opt_.omega_max
         << " rad/s at t = " << t << " s: the loop diverged (the vehicle tumbles)";
      stop_message_ = os.str();
      return false;
    }
    if (!metrics_only_ && n_rows_ >= static_cast<std::size_t>(opt_.max_log_rows)) {
      std::ostringstream os;
      os << "the log reached max_log_rows = " << opt_.max_log_rows << " rows at t = " << t
         << " s: give t_eval (output times) for long runs, or raise max_log_rows";
      stop_message_ = os.str();
      return false;
    }
    return true;
  }

  // --- logging ----------------------------------------------------------------------------------
  /// Writes one row (into the log, or with MetricsOnly into the one-row buffer) and streams it
  /// into the metrics.
  HSUV_FLATTEN void append_row(double t, const StateVector& X, double applied) {
    const Evaluation& ev = evaluate_at(t, X);
    const ControlInput& in = ev.in;
    const ControlOutput& out = ev.out;
    if (law_commands_continuously_ && !lag_) applied = std::clamp(out.delta_cmd, -delta_max_, delta_max_);
    const double sigma = std::clamp(plant_.immersion_at(t, in.kin, regime_).sigma, 0.0, 1.0);
    const std::size_t index = metrics_only_ ? 0 : n_rows_;
    if (index == static_cast<std::size_t>(log_.rows()))
      log_.conservativeResize(std::max<Eigen::Index>(16, 2 * log_.rows()), n_cols_);
    double* r = log_.data() + index * static_cast<std::size_t>(n_cols_);
    ++n_rows_;
    last_row_ = r;
    r[column::t] = t;
    r[column::v] = in.kin.v;
    r[column::alpha] = in.kin.alpha;
    r[column::omega] = X[2];
    r[column::theta] = X[3];
    r[column::x0] = X[4];
    r[column::y0] = X[5];
    r[column::theta_c] = in.theta_c;
    r[column::z1r] = in.z1r;
    r[column::z2r] = in.z2r;
    r[column::e1] = X[3] - in.z1r;
    r[column::e2] = X[2] - in.z2r;
    r[column::s] = out.s;
    r[column::delta_e] = applied;
    r[column::delta_e_cmd] = external_ ? external_command_ : out.delta_cmd;
    r[column::sigma] = sigma;
    r[column::regime] = static_cast<double>(static_cast<int>(regime_));
    r[column::lyapunov] = out.lyapunov;
    for (int j = 0; j < n_ctrl_; ++j) r[column::count + j] = X[kCtrl + j];
    metrics_.row(t, r[column::e1], applied, r[column::omega], r[column::theta], r[column::theta_c],
                 r[column::alpha], count_non_finite(r));
  }

  /// The non-finite values of a row, leaving out the columns NaN by design (s, V of a law that
  /// does not define them). A sum of finite values is finite unless it overflows, and a NaN or
  /// inf makes it non-finite: one sum per row, the count only when it is not finite.
  double count_non_finite(const double* r) const {
    auto probed = [&](int j) { return (j != column::s || s_defined_) && (j != column::lyapunov || lyapunov_defined_); };
    double p0 = 0.0, p1 = 0.0;
    for (int j = 0; j < column::s; ++j) p0 += r[j];
    for (int j = column::s + 1; j < column::lyapunov; ++j) p1 += r[j];
    for (int j = column::lyapunov + 1; j < n_cols_; ++j) p0 += r[j];
    if (s_defined_) p1 += r[column::s];
    if (lyapunov_defined_) p1 += r[column::lyapunov];
    if (std::isfinite(p0) && std::isfinite(p1)) return 0.0;
    double n = 0.0;
    for (int j = 0; j < n_cols_; ++j)
      if (probed(j) && !std::isfinite(r[j])) n += 1.0;
    return n;
  }

  /// The log is written in place into a row-major matrix (no copy at the end: a shrinking
  /// realloc); capacity doubles if the estimate was short.
  void reserve_rows(std::size_t n) {
    log_.resize(metrics_only_ ? 1 : static_cast<Eigen::Index>(std::max<std::size_t>(n, 16)), n_cols_);
    n_rows_ = 0;
  }
  std::size_t n_rows() const { return n_rows_; }
  /// The rows written so far (none with MetricsOnly).
  Eigen::Map<const RowMatrix> rows_so_far() const {
    return {log_.data(), metrics_only_ ? 0 : static_cast<Eigen::Index>(n_rows_), n_cols_};
  }
  double last_row_time() const {
    return last_row_ == nullptr ? -std::numeric_limits<double>::infinity() : last_row_[column::t];
  }
  void append_final(double t, const StateVector& X) {
    if (opt_.t_eval.empty()) {
      if (last_row_time() < t) {
        sample_if_due(t, X);
        append_row(t, X, held_of(X));
      }
    }
  }
  void append_initial_eval(double t0, const StateVector& X) {
    while (next_eval_ < opt_.t_eval.size() && opt_.t_eval[next_eval_] <= t0) {
      append_row(opt_.t_eval[next_eval_], X, held_of(X));
      ++next_eval_;
    }
  }
  /// The metrics of the rows so far; `status` an IntegrationStatus.
  Metrics metrics(IntegrationStatus status) const {
    Vector6 final_state = Vector6::Zero();
    double t_final = 0.0;
    if (last_row_ != nullptr) {
      const double* r = last_row_;
      t_final = r[column::t];
      final_state << r[column::v], r[column::alpha], r[column::omega], r[column::theta], r[column::x0], r[column::y0];
    }
    return metrics_.finish(static_cast<int>(status), t_final, final_state);
  }
  RowMatrix take_log() {
    log_.conservativeResize(metrics_only_ ? 0 : static_cast<Eigen::Index>(n_rows_), n_cols_);
    n_rows_ = 0;
    last_row_ = nullptr;
    return std::move(log_);
  }
  const std::string& stop_message() const { return stop_message_; }

 private:
  ControlOutput law(const ControlInput& in, const double* xc, double* xc_dot) const {
    if constexpr (std::is_same_v<Law, Controller>) {
      return ctrl_.evaluate(in, xc, xc_dot);
    } else {
      return ctrl_.Law::evaluate(in, xc, xc_dot);
    }
  }

  /// The law at one point, with the controller-state rates when they are integrated.
  struct Evaluation {
    ControlInput in;
    ControlOutput out;
    double xc_dot[kMaxStateDim];
  };

  void fill_control_input(double t, const StateVector& X, ControlInput& in) {
    static_assert(kRef == 6, "ControlInput::set reads z1r, z2r at X[6], X[7]");
    in.set(t, X.data(), regime_, [this](double time) { return command_.at(sim_.command(), time); }, sim_.reference());
  }

  /// The perturbation's inputs (Perturbation::apply, with the coefficients formed once).
  PlantInput perturbation_input(double t, const Kinematics& k, double rho_ratio, double applied) const {
    return sim_.perturbation().input(pert_, pert_structured_, t, k, rho_ratio, applied);
  }

  bool cache_hit(double t, const StateVector& X) const {
    if (!(cache_valid_ && t == cache_t_)) return false;
    // Bitwise: a miss on -0 vs +0 is merely a recomputation; NaN never gets here. Word by word
    // (not memcmp): its wide loads of the just-stored cache_x_ would miss store forwarding.
    std::uint64_t diff = 0;
    HSUV_UNROLL(4)
    for (int i = 0; i < dim_; ++i) {
      std::uint64_t a, b;
      std::memcpy(&a, X.data() + i, sizeof a);
      std::memcpy(&b, cache_x_ + i, sizeof b);
      diff |= a ^ b;
    }
    return diff == 0;
  }

  /// The law at an accepted point (sample, log row, first stage of the next step): evaluated
  /// once per (t, X, regime).
  HSUV_FLATTEN const Evaluation& evaluate_at(double t, const StateVector& X) {
    if (cache_hit(t, X)) return cache_;
    fill_control_input(t, X, cache_.in);
    cache_.out = law(cache_.in, X.data() + kCtrl, evaluate_in_rhs_ ? cache_.xc_dot : nullptr);
    cache_t_ = t;
    HSUV_UNROLL(4)
    for (int i = 0; i < dim_; ++i) cache_x_[i] = X[i];
    cache_valid_ = true;
    return cache_;
  }

  double held_of(const StateVector& X) const { return lag_ ? X[act_] : held_; }

  double next_sample_after(double t) const {
    // Sample instants t0 + k T, computed from the index (no drift from repeated addition).
    const double T = opt_.control_period;
    long k = static_cast<long>(std::floor((t - t0_) / T + 1e-9)) + 1;
    return t0_ + static_cast<double>(k) * T;
  }

  HSUV_INLINE void sample_if_due(double t, const StateVector& X) {  // in begin_step's code
    if (continuous_) return;
    if (external_) {
      sample_external(t);
      return;
    }
    if (opt_.control_period > 0.0 && t < next_sample_t_ - 1e-9 * opt_.control_period) return;
    hold_sample(t, std::clamp(evaluate_at(t, X).out.delta_cmd, -delta_max_, delta_max_));
  }

  /// The external command as the sample: at once when it begins, then wherever the law would
  /// be sampled.
  void sample_external(double t) {
    if (opt_.control_period > 0.0 && !force_sample_ && t < next_sample_t_ - 1e-9 * opt_.control_period) return;
    force_sample_ = false;
    hold_sample(t, std::clamp(external_command_, -delta_max_, delta_max_));
  }

  /// Holds the sample u taken at t (through the discrete rate limiter, if any).
  HSUV_INLINE void hold_sample(double t, double u) {
    if (lag_ || !std::isfinite(rate_max_)) {
      held_ = u;
    } else {  // discrete rate limiter at the sample instants
      const double dt = t - last_sample_t_;
      held_ += std::clamp(u - held_, -rate_max_ * dt, rate_max_ * dt);
    }
    last_sample_t_ = t;
    if (opt_.control_period > 0.0) next_sample_t_ = next_sample_after(t);
  }

  const Simulator& sim_;
  const Model& plant_;
  const Law& ctrl_;
  const SimulationOptions& opt_;
  SimulationResult& result_;
  const int n_ctrl_;
  const bool lag_;
  const int act_;
  const int dim_;
  const int n_cols_;
  const bool switch_model_;
  const double delta_max_;
  const double rate_max_;
  const bool continuous_;
  const bool evaluate_in_rhs_;
  const bool perturbed_;
  const PerturbationCoefficientsT<double> pert_;
  const bool pert_structured_;
  const bool metrics_only_;
  bool s_defined_ = true, lyapunov_defined_ = true;
  MetricsAccumulator metrics_;
  const double* last_row_ = nullptr;  // the last row written (in log_)
  Regime regime_ = Regime::Submerged;
  Regime pending_regime_ = Regime::Submerged;
  bool has_pending_regime_ = false;
  double held_ = 0.0;
  double last_sample_t_ = 0.0, next_sample_t_ = 0.0, t0_ = 0.0;
  long sample_index_ = 0;
  std::size_t next_eval_ = 0;
  RowMatrix log_;
  std::size_t n_rows_ = 0;
  std::string stop_message_;
  Evaluation cache_{};
  ControlInput stage_input_{};  // the law's input at a stage that missed the cache
  bool cache_valid_ = false;
  double cache_t_ = 0.0;
  double cache_x_[kMaxStateDim] = {};
  CommandCache command_;
  // The external command (hold_command): whether it is held, its value and until when.
  bool law_commands_continuously_;  // continuous_ while no external command is held
  bool has_kinks_;                  // an input table has breakpoints (next_kink)
  bool external_ = false, force_sample_ = false, input_switched_ = false;
  double external_command_ = 0.0;
  double command_until_ = std::numeric_limits<double>::infinity();
};

StepperOptions stepper_options(const SimulationOptions& o) {
  StepperOptions so;
  so.rtol = o.rtol;
  so.atol = o.atol;
  so.h_max = o.max_step;
  so.dt = o.dt;
  so.max_steps = o.max_steps;
  so.event_tol = o.event_tol;
  so.event_scan_shortcut = o.event_scan_shortcut;
  return so;
}

void require_start(const Simulator& sim, const Vector6& x0) {
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(x0[i])) detail::throw_invalid("x0[" + std::to_string(i) + "]", "finite", x0[i]);
  if (!(x0[0] > sim.options().v_min))
    detail::throw_invalid("x0[0] (v)", "> SimulationOptions.v_min = " + std::to_string(sim.options().v_min) + " m/s", x0[0]);
}

}  // namespace

namespace detail {

/// A closed-loop run in progress: the system, the stepper and the driver between two steps.
class SteppedRun {
 public:
  virtual ~SteppedRun() = default;
  /// elevator: nullptr = the law's command.
  virtual StepResult step(double duration, const double* elevator, Interrupt* interrupt) = 0;
  virtual SimulationResult result() const = 0;
  virtual bool done() const = 0;
  virtual double time() const = 0;
  virtual Eigen::VectorXd full_state() const = 0;
  virtual Eigen::Map<const RowMatrix> log() const = 0;
};

}  // namespace detail

namespace {

/// run() and reset()/step() are the same object: run() is one step to the end. `own` (reset) is
/// the copy of the configuration the run reads, or null (run: the simulator itself).
template <class Law, class Stepper>
class ClosedLoopRun final : public detail::SteppedRun {
  using System = ClosedLoopSystem<Law>;

 public:
  ClosedLoopRun(std::unique_ptr<const Simulator> own, const Simulator& sim, const Vector6& x0,
                const double* controller_initial)
      : own_(std::move(own)),
        sim_(own_ ? *own_ : sim),
        sys_(sim_, result_),
        integration_(stepper_, sys_, stepper_options(sim_.options())) {
    const SimulationOptions& options = sim_.options();
    result_.columns = sim_.columns();
    StateVector X(sys_.dim());
    X.setZero();
    X.template head<6>() = Model::to_body(x0);
    X[System::kRef] = x0[3];  // zr(0) = (theta(0), omega(0))
    X[System::kRef + 1] = x0[2];
    const int nc = sim_.controller().num_states();
    if (controller_initial != nullptr) {
      for (int j = 0; j < nc; ++j) X[System::kCtrl + j] = controller_initial[j];
    } else if (nc > 0) {
      sim_.controller().initial_states(X.data() + System::kCtrl);
    }
    sys_.initialise(0.0, X);
    if (options.log == LogMode::MetricsOnly) {
      sys_.reserve_rows(1);
      sys_.append_initial_eval(0.0, X);
    } else if (options.t_eval.empty()) {
      const double per_step = options.integrator == IntegratorKind::Rk4 ? options.dt : 1e-3;
      sys_.reserve_rows(static_cast<std::size_t>(std::min(options.t_end / per_step, 2e6)) + 16);
    } else {
      sys_.reserve_rows(options.t_eval.size());
      sys_.append_initial_eval(0.0, X);
    }
    integration_.start(0.0, X, options.t_end);
  }

  StepResult step(double duration, const double* elevator, Interrupt* interrupt) override {
    const long first_row = logged_rows();
    const double t0 = stepper_.t();
    const double t_stop = t0 + duration;
    // An external command lands on t_stop; the law's own run pauses at its first point there.
    const double t_pause = elevator != nullptr ? t_stop : t_stop - 1e-9 * std::max(1.0, std::abs(t_stop));
    if (t_pause > t0) {
      if (elevator != nullptr) {
        sys_.hold_command(*elevator, t_stop);
      } else {
        sys_.release_command();
      }
      integration_.set_interrupt(interrupt);
      const bool ended = integration_.advance(t_pause);
      integration_.set_interrupt(nullptr);
      if (ended) finish();
    }
    StepResult r;
    r.first_row = first_row;
    r.rows = logged_rows() - first_row;
    r.t = stepper_.t();
    r.done = done_;
    r.status = done_ ? result_.status : IntegrationStatus::InProgress;
    if (done_) r.message = result_.message;
    return r;
  }

  /// run(): to the end, then the result (moved out).
  SimulationResult run_to_end(Interrupt* interrupt) {
    integration_.set_interrupt(interrupt);
    integration_.advance(std::numeric_limits<double>::infinity());
    finish();
    return std::move(result_);
  }

  SimulationResult result() const override {
    if (done_) return result_;
    SimulationResult r;
    r.columns = result_.columns;
    r.events = result_.events;
    r.status = IntegrationStatus::InProgress;
    std::ostringstream os;
    os << "in progress at t = " << stepper_.t() << " s (t_end = " << sim_.options().t_end << " s)";
    r.message = os.str();
    r.metrics = sys_.metrics(IntegrationStatus::InProgress);
    r.log = log();
    const IntegrationResult ir = integration_.result();
    r.n_steps = ir.n_steps;
    r.n_rejected = ir.n_rejected;
    r.n_rhs = ir.n_rhs;
    r.undefined_columns = undefined_columns();
    return r;
  }

  bool done() const override { return done_; }
  double time() const override { return stepper_.t(); }
  Eigen::VectorXd full_state() const override {
    const StateVector& X = stepper_.x();
    Eigen::VectorXd out(X.size());
    out.head<6>() = Model::to_public(X.template head<6>());
    out.tail(X.size() - 6) = X.tail(X.size() - 6);
    return out;
  }
  Eigen::Map<const RowMatrix> log() const override {
    if (done_) return {result_.log.data(), result_.log.rows(), result_.log.cols()};
    return sys_.rows_so_far();
  }

 private:
  long logged_rows() const { return done_ ? static_cast<long>(result_.log.rows()) : static_cast<long>(sys_.rows_so_far().rows()); }

  std::vector<std::string> undefined_columns() const {
    std::vector<std::string> u;
    const Diagnostics defined = sim_.controller().diagnostics();
    if (!defined.s) u.push_back("s");
    if (!defined.lyapunov) u.push_back("lyapunov");
    return u;
  }

  void finish() {
    if (done_) return;
    sys_.append_final(stepper_.t(), stepper_.x());
    IntegrationResult ir = integration_.take_result();
    result_.status = ir.status;
    result_.n_steps = ir.n_steps;
    result_.n_rejected = ir.n_rejected;
    result_.n_rhs = ir.n_rhs;
    result_.message = ir.status == IntegrationStatus::StoppedBySystem ? sys_.stop_message() : std::move(ir.message);
    result_.metrics = sys_.metrics(ir.status);
    result_.log = sys_.take_log();
    result_.undefined_columns = undefined_columns();
    done_ = true;
  }

  std::unique_ptr<const Simulator> own_;
  const Simulator& sim_;
  SimulationResult result_;  // columns and events as they come; the rest when the run ends
  System sys_;
  Stepper stepper_;
  Integration<Stepper, System> integration_;
  bool done_ = false;
};

template <class T>
struct Tag {
  using type = T;
};

/// f(Tag<Law>, Tag<Stepper>) with the controller's final class (when it is a built-in
/// model-based law: inlined into the right-hand side) and the options' integrator.
template <class F>
decltype(auto) with_run_types(const Simulator& sim, F&& f) {
  auto with_stepper = [&](auto law) -> decltype(auto) {
    switch (sim.options().integrator) {
      case IntegratorKind::Rk4: return f(law, Tag<Rk4>{});
      case IntegratorKind::Dopri5: return f(law, Tag<Dopri5>{});
      case IntegratorKind::Dop853: break;
    }
    return f(law, Tag<Dop853>{});
  };
  // A law of the registry runs with its evaluate() called by name (inlined); others virtually.
  using Result = decltype(with_stepper(Tag<Controller>{}));
  std::optional<Result> out;
  visit_law(sim.controller(), [&](const auto& law) {
    out.emplace(with_stepper(Tag<std::decay_t<decltype(law)>>{}));
  });
  if (out) return Result(std::move(*out));
  return with_stepper(Tag<Controller>{});
}

}  // namespace

SimulationResult Simulator::run(const Vector6& x0, const double* controller_initial, Interrupt* interrupt) const {
  require_start(*this, x0);
  return with_run_types(*this, [&](auto law, auto stepper) {
    ClosedLoopRun<typename decltype(law)::type, typename decltype(stepper)::type> run(nullptr, *this, x0,
                                                                                      controller_initial);
    return run.run_to_end(interrupt);
  });
}

// --- a run step by step -----------------------------------------------------------------------

Simulator::Simulator(const Simulator& other)
    : plant_(other.plant_),
      controller_(other.controller_),
      reference_(other.reference_),
      command_(other.command_),
      perturbation_(other.perturbation_),
      options_(other.options_),
      metrics_(other.metrics_) {}

Simulator& Simulator::operator=(const Simulator& other) {
  if (this != &other) *this = Simulator(other);
  return *this;
}

Simulator::Simulator(Simulator&&) noexcept = default;
Simulator& Simulator::operator=(Simulator&&) noexcept = default;
Simulator::~Simulator() = default;

void Simulator::reset(const Vector6& x0, const double* controller_initial) {
  require_start(*this, x0);
  auto own = std::make_unique<const Simulator>(*this);
  const Simulator& config = *own;
  // Built before the run in progress is dropped: a refused configuration leaves it as it was.
  std::unique_ptr<detail::SteppedRun> next =
      with_run_types(config, [&](auto law, auto stepper) -> std::unique_ptr<detail::SteppedRun> {
        return std::make_unique<ClosedLoopRun<typename decltype(law)::type, typename decltype(stepper)::type>>(
            std::move(own), config, x0, controller_initial);
      });
  stepped_ = std::move(next);
}

const detail::SteppedRun& Simulator::stepped(const char* caller) const {
  if (!stepped_) throw std::invalid_argument(std::string("Simulator.") + caller + ": no run in progress: call reset(x0) first");
  return *stepped_;
}

namespace {
void require_duration(double duration) {
  if (!(duration >= 0.0) || !std::isfinite(duration))
    detail::throw_invalid("Simulator.step duration", ">= 0 and finite [s]", duration);
}
}  // namespace

StepResult Simulator::step(double duration, Interrupt* interrupt) {
  const detail::SteppedRun& run = stepped("step");
  require_duration(duration);
  if (run.done())
    throw std::invalid_argument("Simulator.step: the run has ended at t = " + std::to_string(run.time()) +
                                " s (status " + to_string(run.result().status) + "): call reset(x0) to start another");
  return stepped_->step(duration, nullptr, interrupt);
}

StepResult Simulator::step(double duration, double elevator, Interrupt* interrupt) {
  const detail::SteppedRun& run = stepped("step");
  require_duration(duration);
  detail::require_finite("Simulator.step elevator", elevator);
  if (run.done())
    throw std::invalid_argument("Simulator.step: the run has ended at t = " + std::to_string(run.time()) +
                                " s (status " + to_string(run.result().status) + "): call reset(x0) to start another");
  return stepped_->step(duration, &elevator, interrupt);
}

SimulationResult Simulator::result() const { return stepped("result").result(); }
bool Simulator::running() const { return stepped_ != nullptr; }
bool Simulator::done() const { return stepped("done").done(); }
double Simulator::time() const { return stepped("time").time(); }
Vector6 Simulator::state() const { return stepped("state").full_state().head<6>(); }
Eigen::VectorXd Simulator::full_state() const { return stepped("full_state").full_state(); }
Eigen::Map<const RowMatrix> Simulator::log() const { return stepped("log").log(); }

}  // namespace hsuv
