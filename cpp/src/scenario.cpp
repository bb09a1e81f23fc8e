#include "hsuv/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace hsuv {

namespace {

using VehicleField = double VehicleParams::*;
const std::vector<std::pair<const char*, VehicleField>>& vehicle_fields() {
  static const std::vector<std::pair<const char*, VehicleField>> fields = {
      {"m", &VehicleParams::m},
      {"L", &VehicleParams::L},
      {"d", &VehicleParams::d},
      {"S", &VehicleParams::S},
      {"V", &VehicleParams::V},
      {"Jz", &VehicleParams::Jz},
      {"xc", &VehicleParams::xc},
      {"yc", &VehicleParams::yc},
      {"lambda11", &VehicleParams::lambda11},
      {"lambda22", &VehicleParams::lambda22},
      {"lambda26", &VehicleParams::lambda26},
      {"lambda66", &VehicleParams::lambda66},
      {"Cx", &VehicleParams::Cx},
      {"Cy_alpha", &VehicleParams::Cy_alpha},
      {"Cy_delta", &VehicleParams::Cy_delta},
      {"Cy_omega", &VehicleParams::Cy_omega},
      {"mz_alpha", &VehicleParams::mz_alpha},
      {"mz_delta", &VehicleParams::mz_delta},
      {"mz_omega", &VehicleParams::mz_omega},
      {"delta_max", &VehicleParams::delta_max},
      {"delta_rate_max", &VehicleParams::delta_rate_max},
      {"actuator_tau", &VehicleParams::actuator_tau},
  };
  return fields;
}

using EnvironmentField = double Environment::*;
const std::vector<std::pair<const char*, EnvironmentField>>& environment_fields() {
  static const std::vector<std::pair<const char*, EnvironmentField>> fields = {
      {"rho_water", &Environment::rho_water},
      {"rho_air", &Environment::rho_air},
      {"g", &Environment::g},
      {"x_s", &Environment::x_s},
  };
  return fields;
}

using PerturbationField = double Perturbation::*;
const std::vector<std::pair<const char*, PerturbationField>>& perturbation_fields() {
  static const std::vector<std::pair<const char*, PerturbationField>> fields = {
      {"delta_f3", &Perturbation::delta_f3},
      {"delta_g3", &Perturbation::delta_g3},
      {"phi_amplitude", &Perturbation::phi_amplitude},
      {"phi_omega", &Perturbation::phi_omega},
      {"moment_bias", &Perturbation::moment_bias},
      {"moment_amplitude", &Perturbation::moment_amplitude},
      {"moment_frequency", &Perturbation::moment_frequency},
  };
  return fields;
}

const char* const kStateNames[6] = {"v", "alpha", "omega", "theta", "x0", "y0"};
const char* const kControllerFields[] = {"c", "k", "q_s", "delta", "gamma", "phi_max", "kp", "ki", "kd", "k_aw"};

template <class Table>
auto find_field(const Table& table, const std::string& name) -> decltype(table.front().second) {
  for (const auto& [n, f] : table)
    if (name == n) return f;
  return nullptr;
}

/// The one place that maps a parameter name to its storage: set and get share it.
template <class Config, class Visit>
void visit_parameter(Config& c, const std::string& name, Visit&& visit) {
  const auto dot = name.find('.');
  const std::string group = dot == std::string::npos ? "" : name.substr(0, dot);
  const std::string field = dot == std::string::npos ? name : name.substr(dot + 1);
  if (group == "plant" || group == "vehicle") {
    if (auto f = find_field(vehicle_fields(), field)) {
      visit(c.plant_vehicle.*f);
      if (group == "vehicle") visit(c.vehicle.*f);
      return;
    }
  } else if (group == "environment") {
    if (auto f = find_field(environment_fields(), field)) return visit(c.environment.*f);
  } else if (group == "perturbation") {
    if (auto f = find_field(perturbation_fields(), field)) return visit(c.perturbation.*f);
    for (int j = 0; j < 5; ++j)
      if (field == "delta_k3_" + std::to_string(j + 1)) return visit(c.perturbation.delta_k3[j]);
  } else if (group == "model" && field == "kappa") {
    return visit(c.model.kappa);
  } else if (group == "x0") {
    for (int i = 0; i < 6; ++i)
      if (field == kStateNames[i]) return visit(c.x0[i]);
  } else if (group == "controller") {
    ControllerConfig& k = c.controller;
    // The SMC gains live in two structs (SMC and the adaptive law): keep both in step.
    if (field == "c") { visit(k.sliding_mode.c); return visit(k.adaptive.gains.c); }
    if (field == "k") { visit(k.sliding_mode.k); return visit(k.adaptive.gains.k); }
    if (field == "q_s") { visit(k.sliding_mode.q_s); return visit(k.adaptive.gains.q_s); }
    if (field == "delta") { visit(k.sliding_mode.delta); return visit(k.adaptive.gains.delta); }
    if (field == "gamma") return visit(k.adaptive.gamma);
    if (field == "phi_max") return visit(k.adaptive.phi_max);
    if (field == "kp") { visit(k.feedback_linearization.kp); return visit(k.pid.kp); }
    if (field == "kd") { visit(k.feedback_linearization.kd); return visit(k.pid.kd); }
    if (field == "ki") return visit(k.pid.ki);
    if (field == "k_aw") return visit(k.pid.k_aw);
  }
  throw std::invalid_argument("unknown parameter '" + name +
                              "': names are plant.<field>, vehicle.<field>, environment.<field>, "
                              "controller.<gain>, perturbation.<field>, model.kappa, x0.<state>");
}

}  // namespace

void ScenarioConfig::validate() const {
  vehicle.validate();
  plant_vehicle.validate();
  environment.validate();
  model.validate();
  reference.validate();
  command.validate();
  perturbation.validate();
  options.validate();
  for (int i = 0; i < 6; ++i) detail::require_finite(std::string("x0.") + kStateNames[i], x0[i]);
}

namespace scenarios {
ScenarioConfig paper_fig2() {
  ScenarioConfig c;  // defaults: torpedo_533, ABSMC with the paper's gains, water model, x0, 10 s
  c.model.density = DensityMode::Paper;
  c.controller.kind = ControllerKind::AdaptiveBackstepping;
  c.controller.model = ControllerModel::Water;
  c.reference = ReferenceModel{1.0, 0.3};
  c.command = Command::sine(5.0 * kDegree, 0.1);
  return c;
}

ScenarioConfig paper_fig3() {
  ScenarioConfig c = paper_fig2();
  c.perturbation.delta_f3 = 3.5;
  c.perturbation.delta_g3 = 3.5;
  c.perturbation.density_scaled = true;
  return c;
}
}  // namespace scenarios

std::shared_ptr<const Controller> make_controller(const ScenarioConfig& c) {
  const Model nominal(c.vehicle, c.environment, c.model);
  const ControllerConfig& k = c.controller;
  switch (k.kind) {
    case ControllerKind::OpenLoop:
      return std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(k.open_loop_elevator));
    case ControllerKind::FeedbackLinearization:
      return std::make_shared<FeedbackLinearization>(nominal, k.feedback_linearization, k.model);
    case ControllerKind::SlidingMode:
      return std::make_shared<SlidingModeController>(nominal, k.sliding_mode, k.model);
    case ControllerKind::AdaptiveBackstepping:
      return std::make_shared<AdaptiveBacksteppingSMC>(nominal, k.adaptive, k.model);
    case ControllerKind::Pid:
      return std::make_shared<PidController>(k.pid);
  }
  throw std::invalid_argument("ControllerConfig.kind is not a known controller");
}

Simulator make_simulator(const ScenarioConfig& c) {
  return Simulator(Model(c.plant_vehicle, c.environment, c.model), make_controller(c), c.reference, c.command,
                   c.perturbation, c.options);
}

void set_parameter(ScenarioConfig& config, const std::string& name, double value) {
  // L and d carry S and V with them (VehicleParams::set_length / set_diameter).
  for (const char* group : {"plant.", "vehicle."}) {
    for (auto [field, set] : {std::pair{"L", &VehicleParams::set_length}, {"d", &VehicleParams::set_diameter}}) {
      if (name != std::string(group) + field) continue;
      (config.plant_vehicle.*set)(value);
      if (group[0] == 'v') (config.vehicle.*set)(value);
      return;
    }
  }
  visit_parameter(config, name, [value](double& slot) { slot = value; });
}

void ScenarioConfig::set_vehicle(const VehicleParams& v) {
  vehicle = v;
  plant_vehicle = v;
}

double get_parameter(const ScenarioConfig& config, const std::string& name) {
  double out = 0.0;
  bool first = true;
  // visit_parameter needs a mutable config; reading does not change it.
  visit_parameter(const_cast<ScenarioConfig&>(config), name, [&](double& slot) {
    if (first) out = slot;
    first = false;
  });
  return out;
}

std::vector<std::string> parameter_names() {
  std::vector<std::string> names;
  for (const auto& [n, f] : vehicle_fields()) {
    (void)f;
    names.push_back(std::string("plant.") + n);
    names.push_back(std::string("vehicle.") + n);
  }
  for (const auto& [n, f] : environment_fields()) {
    (void)f;
    names.push_back(std::string("environment.") + n);
  }
  for (const char* n : kControllerFields) names.push_back(std::string("controller.") + n);
  for (const auto& [n, f] : perturbation_fields()) {
    (void)f;
    names.push_back(std::string("perturbation.") + n);
  }
  for (int j = 1; j <= 5; ++j) names.push_back("perturbation.delta_k3_" + std::to_string(j));
  names.push_back("model.kappa");
  for (const char* n : kStateNames) names.push_back(std::string("x0.") + n);
  return names;
}

// ------------------------------------------------------------------------------------------------
std::vector<std::string> Metrics::names() {
  return {"rms_e1",        "max_e1",        "rms_e1_before", "max_e1_before", "rms_e1_during",
          "max_e1_during", "rms_e1_after",  "max_e1_after",  "settling_time", "control_effort",
          "chattering",    "time_saturated", "max_delta",    "exit_time",     "exit_speed",
          "t_final",       "status"};
}

std::vector<double> Metrics::values() const {
  return {rms_e1,        max_e1,        rms_e1_before, max_e1_before, rms_e1_during, max_e1_during,
          rms_e1_after,  max_e1_after,  settling_time, control_effort, chattering,   time_saturated,
          max_delta,     exit_time,     exit_speed,    t_final,       static_cast<double>(status)};
}

Metrics compute_metrics(const SimulationResult& r, double delta_max, double settle_band) {
  Metrics m;
  m.status = static_cast<int>(r.status);
  const auto& L = r.log;
  const Eigen::Index n = L.rows();
  if (n == 0) return m;
  double t_nose = std::numeric_limits<double>::infinity(), t_tail = std::numeric_limits<double>::infinity();
  for (const auto& e : r.events) {
    if (e.name == "nose_reaches_surface") t_nose = std::min(t_nose, e.t);
    if (e.name == "tail_leaves_surface") t_tail = std::min(t_tail, e.t);
    if (e.name == "cb_crosses_surface" && std::isnan(m.exit_time)) {
      m.exit_time = e.t;
      m.exit_speed = e.state[0];
    }
  }
  if (!std::isfinite(t_nose) && std::isfinite(m.exit_time)) t_nose = m.exit_time;  // switch model
  if (!std::isfinite(t_tail) && std::isfinite(m.exit_time)) t_tail = m.exit_time;

  // Time-weighted sums by the trapezoid rule on each interval, assigned to the segment of its
  // midpoint; maxima over the rows of each segment.
  double sq[3] = {0, 0, 0}, span[3] = {0, 0, 0}, sq_all = 0, span_all = 0;
  double mx[3] = {0, 0, 0};
  auto segment = [&](double t) { return t < t_nose ? 0 : (t <= t_tail ? 1 : 2); };
  const double sat = (1.0 - 1e-9) * delta_max;
  double last_outside = 0.0;
  bool ever_outside = false;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = L(i, column::t), e = std::abs(L(i, column::e1)), d = L(i, column::delta_e);
    mx[segment(t)] = std::max(mx[segment(t)], e);
    m.max_e1 = std::max(m.max_e1, e);
    m.max_delta = std::max(m.max_delta, std::abs(d));
    if (e > settle_band) {
      last_outside = t;
      ever_outside = true;
    }
    if (i == 0) continue;
    const double t0 = L(i - 1, column::t), h = t - t0;
    if (h <= 0.0) continue;  // a jump row at an event: same time, no interval
    const double e0 = L(i - 1, column::e1), e1v = L(i, column::e1);
    const double d0 = L(i - 1, column::delta_e);
    const double w = 0.5 * h * (e0 * e0 + e1v * e1v);
    const int seg = segment(0.5 * (t0 + t));
    sq[seg] += w;
    span[seg] += h;
    sq_all += w;
    span_all += h;
    m.control_effort += 0.5 * h * (d0 * d0 + d * d);
    // The elevator is held over each step: the row's value acted on the interval before it.
    if (std::abs(d0) >= sat) m.time_saturated += h;
  }
  for (Eigen::Index i = 1; i < n; ++i) m.chattering += std::abs(L(i, column::delta_e) - L(i - 1, column::delta_e));
  auto rms = [](double s, double T) { return T > 0.0 ? std::sqrt(s / T) : 0.0; };
  m.rms_e1 = rms(sq_all, span_all);
  m.rms_e1_before = rms(sq[0], span[0]);
  m.rms_e1_during = rms(sq[1], span[1]);
  m.rms_e1_after = rms(sq[2], span[2]);
  m.max_e1_before = mx[0];
  m.max_e1_during = mx[1];
  m.max_e1_after = mx[2];
  m.settling_time = ever_outside ? last_outside : 0.0;
  m.t_final = L(n - 1, column::t);
  const auto row = L.row(n - 1);
  m.final_state << row[column::v], row[column::alpha], row[column::omega], row[column::theta], row[column::x0],
      row[column::y0];
  return m;
}

}  // namespace hsuv
