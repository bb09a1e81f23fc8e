#include "hsuv/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hsuv {

// ------------------------------------------------------------------------------------------------
// Open loop

ElevatorSchedule ElevatorSchedule::constant(double delta_e) {
  detail::require_finite("elevator", delta_e);
  ElevatorSchedule e;
  e.constant_ = delta_e;
  return e;
}

ElevatorSchedule ElevatorSchedule::table(std::vector<double> times, std::vector<double> values) {
  if (times.empty() || times.size() != values.size())
    throw std::invalid_argument("elevator table must have rows (t, delta_e): non-empty, two columns");
  for (std::size_t i = 0; i < times.size(); ++i) {
    detail::require_finite("elevator table t[" + std::to_string(i) + "]", times[i]);
    detail::require_finite("elevator table delta_e[" + std::to_string(i) + "]", values[i]);
    if (i > 0 && !(times[i] > times[i - 1]))
      detail::throw_invalid("elevator table t[" + std::to_string(i) + "]", "strictly increasing", times[i]);
  }
  ElevatorSchedule e;
  e.times_ = std::move(times);
  e.values_ = std::move(values);
  return e;
}

ElevatorSchedule ElevatorSchedule::function(std::function<double(double, const Vector6&)> f) {
  if (!f) throw std::invalid_argument("elevator must be callable");
  ElevatorSchedule e;
  e.function_ = std::move(f);
  return e;
}

double ElevatorSchedule::value(double t, const Vector6& x) const {
  if (function_) return function_(t, x);
  if (times_.empty()) return constant_;
  if (t <= times_.front()) return values_.front();
  if (t >= times_.back()) return values_.back();
  const auto hi = static_cast<std::size_t>(std::upper_bound(times_.begin(), times_.end(), t) - times_.begin());
  const double w = (t - times_[hi - 1]) / (times_[hi] - times_[hi - 1]);
  return values_[hi - 1] + w * (values_[hi] - values_[hi - 1]);
}

ControlOutput ElevatorSchedule::evaluate(const ControlInput& in, const double*, double*) const {
  ControlOutput out;
  out.delta_cmd = value(in.t, in.x);
  return out;
}

// ------------------------------------------------------------------------------------------------
// Shared pieces

double switching_value(Switching kind, double s, double delta) {
  switch (kind) {
    case Switching::Sign: return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
    case Switching::BoundaryLayer: return s / (std::abs(s) + delta);
    case Switching::Saturation: return std::clamp(s / delta, -1.0, 1.0);
  }
  return 0.0;
}

void SlidingModeGains::validate() const {
  detail::require_positive("SlidingModeGains.c", c);
  detail::require_non_negative("SlidingModeGains.k", k);
  detail::require_non_negative("SlidingModeGains.q_s", q_s);
  detail::require_positive("SlidingModeGains.delta", delta);
}

ModelBasedController::ModelBasedController(Model model, ControllerModel which)
    : model_(std::move(model)), which_(which) {}

Immersion ModelBasedController::immersion(const ControlInput& in) const {
  switch (which_) {
    case ControllerModel::Water: return Immersion{1.0, 0.0};
    case ControllerModel::Air: return Immersion{0.0, 0.0};
    case ControllerModel::Scheduled: return model_.immersion(in.kin, in.phase);
  }
  return Immersion{};
}

PitchChannel ModelBasedController::pitch_channel(const ControlInput& in) const {
  return model_.pitch_channel(in.t, in.kin, immersion(in));
}

double ModelBasedController::invert(double numerator, double g3h) const {
  const double limit = 1000.0 * model_.vehicle().delta_max;
  if (!(std::abs(g3h) > 1e-300)) return numerator > 0 ? -limit : limit;  // g3 < 0
  return std::clamp(numerator / g3h, -limit, limit);
}

namespace {
struct TrackingErrors {
  double e1, e2;
};
TrackingErrors errors_of(const ControlInput& in) { return {in.x[3] - in.z1r, in.x[2] - in.z2r}; }
}  // namespace

// ------------------------------------------------------------------------------------------------
void FeedbackLinearizationGains::validate() const {
  detail::require_non_negative("FeedbackLinearization.kp", kp);
  detail::require_non_negative("FeedbackLinearization.kd", kd);
}

FeedbackLinearization::FeedbackLinearization(Model model, Gains gains, ControllerModel which)
    : ModelBasedController(std::move(model), which), gains_(gains) {
  gains_.validate();
}

ControlOutput FeedbackLinearization::evaluate(const ControlInput& in, const double*, double*) const {
  const auto [e1, e2] = errors_of(in);
  const PitchChannel pc = pitch_channel(in);
  ControlOutput out;
  out.delta_cmd = invert(in.z2r_dot - pc.f3 - gains_.kd * e2 - gains_.kp * e1, pc.g3);
  out.lyapunov = 0.5 * (gains_.kp * e1 * e1 + e2 * e2);
  return out;
}

// ------------------------------------------------------------------------------------------------
SlidingModeController::SlidingModeController(Model model, SlidingModeGains gains, ControllerModel which)
    : ModelBasedController(std::move(model), which), gains_(gains) {
  gains_.validate();
}

ControlOutput SlidingModeController::evaluate(const ControlInput& in, const double*, double*) const {
  const auto [e1, e2] = errors_of(in);
  const SlidingModeGains& g = gains_;
  const double s = g.c * e1 + e2;
  const PitchChannel pc = pitch_channel(in);
  ControlOutput out;
  out.s = s;
  out.delta_cmd = invert(in.z2r_dot - pc.f3 - g.c * e2 - g.k * s - g.q_s * switching_value(g.switching, s, g.delta), pc.g3);
  out.lyapunov = 0.5 * s * s;
  return out;
}

// ------------------------------------------------------------------------------------------------
void AdaptiveSettings::validate() const {
  gains.validate();
  detail::require_non_negative("AdaptiveBacksteppingSMC.gamma", gamma);
  detail::require_positive("AdaptiveBacksteppingSMC.phi_max", phi_max);
  for (int j = 0; j < 5; ++j) {
    detail::require_positive("AdaptiveBacksteppingSMC.scale[" + std::to_string(j) + "]", scale[j]);
    detail::require_finite("AdaptiveBacksteppingSMC.weights[" + std::to_string(j) + "]", weights[j]);
    detail::require_finite("AdaptiveBacksteppingSMC.phi_reference[" + std::to_string(j) + "]", phi_reference[j]);
  }
}

AdaptiveBacksteppingSMC::AdaptiveBacksteppingSMC(Model model, Settings settings, ControllerModel which)
    : ModelBasedController(std::move(model), which), settings_(settings) {
  settings_.validate();
}

std::vector<std::string> AdaptiveBacksteppingSMC::state_names() const {
  if (settings_.regressor == Regressor::Scalar) return {"phihat"};
  return {"phihat_0", "phihat_1", "phihat_2", "phihat_3", "phihat_4"};
}

void AdaptiveBacksteppingSMC::regressor(const ControlInput& in, const Immersion& im, double* dbar) const {
  const Settings& st = settings_;
  const Vector5 d = Model::regressor(in.kin);
  double r = 1.0;
  if (st.density_scaled) r = model_.medium(im).rho / model_.environment().rho_water;
  if (st.regressor == Regressor::Vector) {
    for (int j = 0; j < 5; ++j) dbar[j] = r * d[j] / st.scale[j];
  } else {
    double sum = 0.0;
    for (int j = 0; j < 5; ++j) sum += st.weights[j] * d[j] / st.scale[j];
    dbar[0] = r * sum;
  }
}

ControlOutput AdaptiveBacksteppingSMC::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  const Settings& st = settings_;
  const SlidingModeGains& g = st.gains;
  const auto [e1, e2] = errors_of(in);
  const double s = g.c * e1 + e2;
  const Immersion im = immersion(in);
  const PitchChannel pc = model_.pitch_channel(in.t, in.kin, im);
  const int n = num_states();
  double dbar[5];
  regressor(in, im, dbar);
  double phi_term = 0.0;
  for (int j = 0; j < n; ++j) phi_term += xc[j] * dbar[j];

  const double numerator = in.z2r_dot - pc.f3 - g.c * e2 - (st.backstep ? e1 : 0.0) - phi_term - g.k * s -
                           g.q_s * switching_value(g.switching, s, g.delta);
  ControlOutput out;
  out.s = s;
  out.delta_cmd = invert(numerator, pc.g3);
  double tilde = 0.0;
  for (int j = 0; j < n; ++j) tilde += (st.phi_reference[j] - xc[j]) * (st.phi_reference[j] - xc[j]);
  out.lyapunov = 0.5 * ((st.backstep ? e1 * e1 : 0.0) + s * s) + (st.gamma > 0 ? 0.5 * tilde / st.gamma : 0.0);

  if (xc_dot != nullptr) {
    // Lipschitz fade of adaptation while the actuator saturates (a hard freeze would make the
    // closed loop discontinuous): mu = clip((1.1 dmax - |u|) / (0.1 dmax), 0, 1).
    double mu = 1.0;
    if (st.saturation_fade) {
      const double dmax = model_.vehicle().delta_max;
      mu = std::clamp((1.1 * dmax - std::abs(out.delta_cmd)) / (0.1 * dmax), 0.0, 1.0);
    }
    for (int j = 0; j < n; ++j) {
      double rate = mu * st.gamma * dbar[j] * s;
      // Projection: rates pointing out of |phihat_j| <= phi_max are zeroed.
      if ((xc[j] >= st.phi_max && rate > 0.0) || (xc[j] <= -st.phi_max && rate < 0.0)) rate = 0.0;
      xc_dot[j] = rate;
    }
  }
  return out;
}

// ------------------------------------------------------------------------------------------------
void PidGains::validate() const {
  detail::require_non_negative("PidController.kp", kp);
  detail::require_non_negative("PidController.ki", ki);
  detail::require_non_negative("PidController.kd", kd);
  detail::require_non_negative("PidController.k_aw", k_aw);
  detail::require_positive("PidController.delta_max", delta_max);
}

PidController::PidController(Gains gains) : gains_(gains) { gains_.validate(); }

ControlOutput PidController::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  const auto [e1, e2] = errors_of(in);
  const Gains& g = gains_;
  ControlOutput out;
  out.delta_cmd = g.kp * e1 + g.ki * xc[0] + g.kd * e2;
  if (xc_dot != nullptr) {
    const double excess = std::clamp(out.delta_cmd, -g.delta_max, g.delta_max) - out.delta_cmd;
    xc_dot[0] = e1 + (g.ki > 0.0 ? g.k_aw * excess / g.ki : 0.0);
  }
  return out;
}

}  // namespace hsuv
