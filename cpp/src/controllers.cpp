#include "hsuv/controllers.hpp"

#include <algorithm>
#include <cmath>

#include "hsuv/field.hpp"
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
  detail::validate_table("elevator", times, values);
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
  if (function_) {
    const double d = function_(t, x);
    if (!std::isfinite(d))
      throw std::invalid_argument("elevator function returned a non-finite value at t = " + std::to_string(t) + " s");
    return d;
  }
  if (times_.empty()) return constant_;
  return detail::interpolate(times_, values_, t);
}

ControlOutput ElevatorSchedule::evaluate(const ControlInput& in, const double*, double*) const {
  ControlOutput out;
  out.delta_cmd = value(in.t, in.x);
  return out;
}

// ------------------------------------------------------------------------------------------------
// Shared pieces

void SlidingModeGains::validate() const { check_fields(*this); }

ControllerModel resolve_controller_model(ControllerModel which, DensityMode density) {
  if (which != ControllerModel::Auto) return which;
  return density == DensityMode::Paper ? ControllerModel::Water : ControllerModel::Scheduled;
}

ModelBasedController::ModelBasedController(Model model, ControllerModel which)
    : model_(std::move(model)), which_(resolve_controller_model(which, model_.options().density)) {
  // The unused gains keep their defaults (a law reads only its own).
  const double dmax = model_.vehicle().delta_max;
  const SlidingModeGains smc{};
  const FeedbackLinearizationGains fl{};
  const AdaptiveSettings adaptive{};
  coefficients_.c = smc.c;
  coefficients_.k = smc.k;
  coefficients_.q_s = smc.q_s;
  coefficients_.delta = smc.delta;
  coefficients_.kp = fl.kp;
  coefficients_.kd = fl.kd;
  coefficients_.gamma = adaptive.gamma;
  coefficients_.phi_max = adaptive.phi_max;
  coefficients_.limit = 1000.0 * dmax;
  coefficients_.fade_top = 1.1 * dmax;
  coefficients_.fade_gain = 1.0 / (0.1 * dmax);  // a reciprocal: the law multiplies
}

void ModelBasedController::set_sliding_mode_gains(const SlidingModeGains& g) {
  coefficients_.c = g.c;
  coefficients_.k = g.k;
  coefficients_.q_s = g.q_s;
  coefficients_.delta = g.delta;
  law_options_.switching = g.switching;
}

// ------------------------------------------------------------------------------------------------
void FeedbackLinearizationGains::validate() const { check_fields(*this); }

FeedbackLinearization::FeedbackLinearization(Model model, Settings settings, ControllerModel which)
    : ModelBasedLaw(std::move(model), which), settings_(settings) {
  settings_.validate();
  coefficients_.kp = settings_.kp;
  coefficients_.kd = settings_.kd;
}

// ------------------------------------------------------------------------------------------------
SlidingModeController::SlidingModeController(Model model, Settings settings, ControllerModel which)
    : ModelBasedLaw(std::move(model), which), settings_(settings) {
  settings_.validate();
  set_sliding_mode_gains(settings_);
}

// ------------------------------------------------------------------------------------------------
void AdaptiveSettings::validate() const { check_fields(*this); }  // the gains by theirs

AdaptiveBacksteppingSMC::AdaptiveBacksteppingSMC(Model model, Settings settings, ControllerModel which)
    : ModelBasedLaw(std::move(model), which), settings_(settings) {
  settings_.validate();
  set_sliding_mode_gains(settings_.gains);
  coefficients_.gamma = settings_.gamma;
  coefficients_.phi_max = settings_.phi_max;
  law_options_.backstep = settings_.backstep;
  law_options_.density_scaled = settings_.density_scaled;
  law_options_.saturation_fade = settings_.saturation_fade;
  for (int j = 0; j < 5; ++j) {
    law_options_.inverse_scale[j] = 1.0 / settings_.scale[j];  // the law multiplies
    law_options_.weights[j] = settings_.weights[j];
    law_options_.phi_reference[j] = settings_.phi_reference[j];
  }
}

std::vector<std::string> AdaptiveBacksteppingSMC::state_names() const {
  if (settings_.regressor == Regressor::Scalar) return {"phihat"};
  return {"phihat_0", "phihat_1", "phihat_2", "phihat_3", "phihat_4"};
}

// ------------------------------------------------------------------------------------------------
void PidGains::validate() const { check_fields(*this); }

PidController::PidController(Settings settings) : settings_(settings) { settings_.validate(); }

ControlOutput PidController::evaluate(const ControlInput& in, const double* xc, double* xc_dot) const {
  const auto [e1, e2] = detail::errors_of(in);
  const Settings& g = settings_;
  ControlOutput out;
  out.delta_cmd = g.kp * e1 + g.ki * xc[0] + g.kd * e2;
  if (xc_dot != nullptr) {
    const double excess = std::clamp(out.delta_cmd, -g.delta_max, g.delta_max) - out.delta_cmd;
    xc_dot[0] = e1 + (g.ki > 0.0 ? g.k_aw * excess / g.ki : 0.0);
  }
  return out;
}

}  // namespace hsuv
