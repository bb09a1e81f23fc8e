#include "hsuv/scenario.hpp"

#include "hsuv/fields.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace hsuv {

namespace {

// The names of the number fields come from the field lists (fields.hpp).
const auto& vehicle_fields() { return parameter_fields<VehicleParams>(); }
const auto& environment_fields() { return parameter_fields<Environment>(); }
const auto& perturbation_fields() { return parameter_fields<Perturbation>(); }
const auto& sea_fields() { return parameter_fields<SeaState>(); }

/// Calls visit(slot) for the parameter `name` of every law's settings that has one (the SMC
/// gains live in sliding_mode and in adaptive.gains, kp in the FL and PID gains: all kept in
/// step); the first visited is the one get_parameter reads. Returns whether any had it.
template <class Visit>
bool visit_controller_field(ControllerConfig& k, const std::string& name, Visit&& visit) {
  bool found = false;
  for_each_law([&](const auto& law) {
    for_each_parameter(k.*(law.settings), [&](const char* n, double& slot) {
      if (name == n) {
        visit(slot);
        found = true;
      }
    });
  });
  return found;
}

/// controller.<name> for each parameter of the laws' settings, once each.
std::vector<std::string> controller_field_names() {
  std::vector<std::string> names;
  const ControllerConfig defaults{};
  for_each_law([&](const auto& law) {
    for_each_parameter(defaults.*(law.settings), [&](const char* n, const double&) {
      if (std::find(names.begin(), names.end(), n) == names.end()) names.emplace_back(n);
    });
  });
  return names;
}

const char* const kStateNames[6] = {"v", "alpha", "omega", "theta", "x0", "y0"};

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
  } else if (group == "sea") {
    if (auto f = find_field(sea_fields(), field)) return visit(c.environment.sea.*f);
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
    if (visit_controller_field(c.controller, field, visit)) return;
  }
  throw std::invalid_argument("unknown parameter '" + name +
                              "': names are plant.<field>, vehicle.<field>, environment.<field>, "
                              "sea.<field>, controller.<gain>, perturbation.<field>, model.kappa, x0.<state>");
}

}  // namespace

void VerdictBounds::validate() const {
  detail::require_non_negative("VerdictBounds.settle_after", settle_after);
  detail::require_positive("VerdictBounds.max_e1_settled", max_e1_settled);
  detail::require_non_negative("VerdictBounds.max_time_saturated", max_time_saturated);
  detail::require_positive("VerdictBounds.max_theta_error", max_theta_error);
  detail::require_positive("VerdictBounds.max_omega", max_omega);
}

void ScenarioConfig::validate() const {
  vehicle.validate();
  plant_vehicle.validate();
  environment.validate();
  model.validate();
  reference.validate();
  command.validate();
  perturbation.validate();
  options.validate();
  verdict.validate();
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
  const ControllerConfig& k = c.controller;
  if (k.kind == ControllerKind::OpenLoop)
    return std::make_shared<ElevatorSchedule>(ElevatorSchedule::constant(k.open_loop_elevator));
  std::shared_ptr<const Controller> out;
  for_each_law([&](const auto& law) {
    using Law = typename std::decay_t<decltype(law)>::law_type;
    if (law.kind != k.kind) return;
    if constexpr (std::is_base_of_v<ModelBasedController, Law>) {
      out = std::make_shared<Law>(Model(c.vehicle, c.environment, c.model), k.*(law.settings), k.model);
    } else {
      out = std::make_shared<Law>(k.*(law.settings));
    }
  });
  if (!out) throw std::invalid_argument("ControllerConfig.kind is not a known controller");
  return out;
}

Simulator make_simulator(const ScenarioConfig& c) {
  Simulator sim(Model(c.plant_vehicle, c.environment, c.model), make_controller(c), c.reference, c.command,
                c.perturbation, c.options);
  sim.set_metrics_settings(MetricsSettings{}.settle_band, c.verdict.settle_after);
  return sim;
}

SimulationResult run_for_metrics(const ScenarioConfig& c, double settle_band, Interrupt* interrupt) {
  Simulator sim = make_simulator(c);
  sim.options().log = LogMode::MetricsOnly;
  sim.set_metrics_settings(settle_band, c.verdict.settle_after);
  return sim.run(c.x0, nullptr, interrupt);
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
  if (name == "sea.state") {  // the WMO code: Hs and a typical Tp together (an irregular sea)
    double hs = 0.0, tp = 0.0;
    if (value != std::floor(value) || !sea_state_code(static_cast<int>(value), hs, tp))
      detail::throw_invalid("sea.state", "a WMO sea-state code 2, 3, ..., 8", value);
    SeaState& sea = config.environment.sea;
    if (sea.kind == SeaState::Kind::None || sea.kind == SeaState::Kind::Regular) sea.kind = SeaState::Kind::Jonswap;
    sea.height = hs;
    sea.period = tp;
    return;
  }
  if (name == "sea.seed") {  // an integer field: each value its own irregular sea
    if (value != std::floor(value) || !(value >= 0.0) || value > 2147483647.0)
      detail::throw_invalid("sea.seed", "an integer in [0, 2147483647]", value);
    config.environment.sea.seed = static_cast<int>(value);
    return;
  }
  visit_parameter(config, name, [value](double& slot) { slot = value; });
}

void ScenarioConfig::set_vehicle(const VehicleParams& v) {
  vehicle = v;
  plant_vehicle = v;
}

double get_parameter(const ScenarioConfig& config, const std::string& name) {
  if (name == "sea.state") {  // the code whose Hs and Tp the sea has, else NaN
    const SeaState& sea = config.environment.sea;
    for (int code = 2; code <= 8; ++code) {
      double hs = 0.0, tp = 0.0;
      sea_state_code(code, hs, tp);
      if (sea.kind != SeaState::Kind::None && sea.kind != SeaState::Kind::Regular && sea.height == hs &&
          sea.period == tp)
        return code;
    }
    return std::numeric_limits<double>::quiet_NaN();
  }
  if (name == "sea.seed") return config.environment.sea.seed;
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
  for (const auto& [n, f] : sea_fields()) {
    (void)f;
    names.push_back(std::string("sea.") + n);
  }
  names.push_back("sea.state");
  names.push_back("sea.seed");
  for (const auto& n : controller_field_names()) names.push_back("controller." + n);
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
          "t_final",       "max_e1_settled", "max_omega",    "max_theta_error", "max_alpha",
          "non_finite",    "status"};
}

std::vector<double> Metrics::values() const {
  return {rms_e1,        max_e1,        rms_e1_before, max_e1_before, rms_e1_during, max_e1_during,
          rms_e1_after,  max_e1_after,  settling_time, control_effort, chattering,   time_saturated,
          max_delta,     exit_time,     exit_speed,    t_final,       max_e1_settled, max_omega,  max_theta_error,
          max_alpha,     non_finite,    static_cast<double>(status)};
}

Metrics compute_metrics(const SimulationResult& r, double delta_max, double settle_band, double settle_after) {
  MetricsSettings settings;
  settings.delta_max = delta_max;
  settings.settle_band = settle_band;
  settings.settle_after = settle_after;
  MetricsAccumulator acc(settings);
  const RowMatrix& L = r.log;
  const Eigen::Index n = L.rows();
  if (n > 0 && L.cols() < column::count)
    throw std::invalid_argument("SimulationResult.log has " + std::to_string(L.cols()) + " columns, fewer than the " +
                                std::to_string(static_cast<int>(column::count)) + " of a simulator's log");
  for (const auto& e : r.events) {
    if (e.name == "nose_reaches_surface") acc.event(kCrossNose, +1, e.t, e.state[0]);
    if (e.name == "cb_crosses_surface") acc.event(kCrossCentre, +1, e.t, e.state[0]);
    if (e.name == "tail_leaves_surface") acc.event(kCrossTail, +1, e.t, e.state[0]);
  }
  std::vector<bool> defined(static_cast<std::size_t>(L.cols()), true);
  for (const auto& name : r.undefined_columns)
    for (std::size_t j = 0; j < r.columns.size() && j < defined.size(); ++j)
      if (r.columns[j] == name) defined[j] = false;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = L(i, column::t);
    if (i > 0 && t < L(i - 1, column::t))
      throw std::invalid_argument("SimulationResult.log: the time decreases at row " + std::to_string(i) + " (t = " +
                                  std::to_string(t) + " s after " + std::to_string(L(i - 1, column::t)) + " s)");
    double non_finite = 0.0;
    for (Eigen::Index j = 0; j < L.cols(); ++j)
      if (defined[static_cast<std::size_t>(j)] && !std::isfinite(L(i, j))) non_finite += 1.0;
    acc.row(t, L(i, column::e1), L(i, column::delta_e), L(i, column::omega), L(i, column::theta),
            L(i, column::theta_c), L(i, column::alpha), non_finite);
  }
  Vector6 final_state = Vector6::Zero();
  double t_final = 0.0;
  if (n > 0) {
    const auto row = L.row(n - 1);
    t_final = row[column::t];
    final_state << row[column::v], row[column::alpha], row[column::omega], row[column::theta], row[column::x0],
        row[column::y0];
  }
  return acc.finish(static_cast<int>(r.status), t_final, final_state);
}

// ------------------------------------------------------------------------------------------------
const char* to_string(VerdictKind kind) {
  switch (kind) {
    case VerdictKind::Tracked: return "tracked";
    case VerdictKind::Completed: return "completed";
    case VerdictKind::LostTracking: return "lost_tracking";
    case VerdictKind::Saturated: return "saturated";
    case VerdictKind::Tumbled: return "tumbled";
    case VerdictKind::Diverged: return "diverged";
    case VerdictKind::Stalled: return "stalled";
    case VerdictKind::Failed: return "failed";
  }
  return "failed";
}

namespace {
std::string number(double x) {
  std::ostringstream os;
  os << std::setprecision(4) << x;
  return os.str();
}
std::string degrees(double rad) { return number(rad / kDegree) + " deg"; }
}  // namespace

Verdict judge(const Metrics& m, const std::string& message, const VerdictBounds& b, bool closed_loop, double v_min) {
  auto verdict = [](VerdictKind kind, std::string reason) { return Verdict{kind, std::move(reason)}; };
  const double v_final = m.final_state[0], omega_final = std::abs(m.final_state[2]);
  if (m.status != static_cast<int>(IntegrationStatus::Success)) {
    const std::string why = message.empty() ? "the run stopped at t = " + number(m.t_final) + " s" : message;
    if (m.status == static_cast<int>(IntegrationStatus::NonFiniteState) || !m.final_state.allFinite())
      return verdict(VerdictKind::Diverged, why);
    // Stalled: the step size collapsed (StepSizeTooSmall, Stalled) or the vehicle came to rest.
    if (m.status == static_cast<int>(IntegrationStatus::Stalled) ||
        m.status == static_cast<int>(IntegrationStatus::StepSizeTooSmall) || v_final < v_min)
      return verdict(VerdictKind::Stalled, why);
    if (omega_final > b.max_omega) return verdict(VerdictKind::Diverged, why);
    return verdict(VerdictKind::Failed, why);
  }
  // exit_time and exit_speed are NaN by design without a CB crossing; every other metric is finite.
  // The metrics come first: both batch engines see them alike (the kernel counts non-finite
  // values of fewer columns, see lanes_kernel.hpp).
  const std::vector<std::string> names = Metrics::names();
  const std::vector<double> values = m.values();
  const bool crossed = std::isfinite(m.exit_time);
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!crossed && (names[i] == "exit_time" || names[i] == "exit_speed")) continue;
    if (!std::isfinite(values[i]))
      return verdict(VerdictKind::Diverged, "the metric " + names[i] + " is not finite (" + number(values[i]) + ")");
  }
  if (m.non_finite > 0.0)
    return verdict(VerdictKind::Diverged, number(m.non_finite) + " logged values are not finite (NaN or inf)");
  if (!m.final_state.allFinite()) return verdict(VerdictKind::Diverged, "the final state is not finite");
  if (closed_loop && m.max_theta_error > b.max_theta_error)
    return verdict(VerdictKind::Tumbled, "max |theta - theta_c| = " + degrees(m.max_theta_error) + " > " +
                                             degrees(b.max_theta_error));
  if (m.max_omega > b.max_omega)
    return verdict(VerdictKind::Tumbled,
                   "max |omega| = " + number(m.max_omega) + " rad/s > " + number(b.max_omega) + " rad/s");
  if (!closed_loop) return verdict(VerdictKind::Completed, "open loop: reached t_end within the |omega| bound");
  if (m.time_saturated > b.max_time_saturated)
    return verdict(VerdictKind::Saturated, "the elevator was at its limit for " + number(m.time_saturated) + " s > " +
                                               number(b.max_time_saturated) + " s");
  const std::string window = m.t_final >= b.settle_after ? "max |e1| after " + number(b.settle_after) + " s = "
                                                         : "|e1| at the end (t = " + number(m.t_final) + " s) = ";
  if (m.max_e1_settled > b.max_e1_settled)
    return verdict(VerdictKind::LostTracking,
                   window + degrees(m.max_e1_settled) + " > " + degrees(b.max_e1_settled));
  return verdict(VerdictKind::Tracked, window + degrees(m.max_e1_settled) + " <= " + degrees(b.max_e1_settled));
}

Verdict judge(const Metrics& m, const std::string& message, const ScenarioConfig& c) {
  return judge(m, message, c.verdict, c.controller.kind != ControllerKind::OpenLoop, c.options.v_min);
}

}  // namespace hsuv
