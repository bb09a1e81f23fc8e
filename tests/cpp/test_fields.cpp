// The field lists (fields.hpp): the bound of each listed field is what validate() enforces, with
// the one error format, and every listed number field is a parameter name that sets it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "hsuv/fields.hpp"

namespace hsuv {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

/// Values outside a bound (each must be refused).
std::vector<double> outside(Bound b) {
  switch (b) {
    case Bound::Any: return {};
    case Bound::Finite: return {kNaN, kInf, -kInf};
    case Bound::Positive: return {0.0, -1.0, kNaN, kInf};
    case Bound::NonNegative: return {-1e-3, kNaN, kInf};
    case Bound::PositiveOrInf: return {0.0, -2.0, kNaN};
    case Bound::UnitInterval: return {-0.1, 1.5, kNaN};
    case Bound::FiniteOrNaN: return {kInf, -kInf};
  }
  return {};
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

/// For each listed field with a bound and each value outside it: validate() refuses the struct
/// with "<Owner>.<field> must be <bound> (got <value>)" (a vector: its entry [2]), the same
/// message as the list's own check. Returns the number of cases tried.
template <class Owner>
int expect_bounds_refused() {
  int cases = 0;
  const std::string owner = field_owner<Owner>();
  for_each_field<Owner>([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    for (double bad : outside(f.bound)) {
      Owner obj{};
      std::string name = owner + "." + f.name;
      if constexpr (std::is_floating_point_v<T>) {
        obj.*(f.member) = bad;
      } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
        if (!std::isfinite(bad)) continue;
        obj.*(f.member) = static_cast<T>(bad);
      } else if constexpr (detail::is_eigen_vector<T>::value) {
        (obj.*(f.member))[2] = bad;
        name += "[2]";
      } else {
        continue;
      }
      ++cases;
      const std::string from_validate = message_of([&] { obj.validate(); });
      const std::string from_list = message_of([&] { check_fields(obj); });
      SCOPED_TRACE(name + " = " + std::to_string(bad));
      EXPECT_EQ(from_validate.rfind(name + " must be ", 0), 0u) << from_validate;
      EXPECT_NE(from_validate.find(" (got "), std::string::npos) << from_validate;
      EXPECT_EQ(from_validate, from_list);
    }
  });
  // The defaults are inside every bound.
  EXPECT_NO_THROW(Owner{}.validate());
  EXPECT_NO_THROW(check_fields(Owner{}));
  return cases;
}

TEST(Fields, EveryBoundIsWhatValidateRefusesInTheOneFormat) {
  EXPECT_GT(expect_bounds_refused<Thrust>(), 0);
  EXPECT_GT(expect_bounds_refused<VehicleParams>(), 40);
  EXPECT_GT(expect_bounds_refused<Environment>(), 5);
  EXPECT_GT(expect_bounds_refused<ModelOptions>(), 0);
  EXPECT_GT(expect_bounds_refused<ReferenceModel>(), 0);
  EXPECT_GT(expect_bounds_refused<Command>(), 0);
  EXPECT_GT(expect_bounds_refused<Perturbation>(), 10);
  EXPECT_GT(expect_bounds_refused<SlidingModeGains>(), 0);
  EXPECT_GT(expect_bounds_refused<FeedbackLinearizationGains>(), 0);
  EXPECT_GT(expect_bounds_refused<AdaptiveSettings>(), 0);
  EXPECT_GT(expect_bounds_refused<PidGains>(), 0);
  EXPECT_GT(expect_bounds_refused<SimulationOptions>(), 10);
  EXPECT_GT(expect_bounds_refused<VerdictBounds>(), 0);
}

TEST(Fields, MessagesNameFieldBoundAndValue) {
  VehicleParams v;
  v.m = -1.0;
  EXPECT_EQ(message_of([&] { v.validate(); }), "VehicleParams.m must be > 0 (got -1)");
  v = VehicleParams{};
  v.delta_rate_max = 0.0;
  EXPECT_EQ(message_of([&] { v.validate(); }), "VehicleParams.delta_rate_max must be > 0 (inf = no rate limit) (got 0)");
  v = VehicleParams{};
  v.delta_rate_max = kInf;  // no rate limit
  EXPECT_NO_THROW(v.validate());
  Environment e;
  e.x_s = kNaN;
  EXPECT_EQ(message_of([&] { e.validate(); }), "Environment.x_s must be finite (got nan)");
  // A nested struct is checked by its own validate().
  v = VehicleParams{};
  v.thrust.rate = kInf;
  EXPECT_EQ(message_of([&] { v.validate(); }), "Thrust.rate must be finite (got inf)");
}

bool has_name(const std::vector<std::string>& names, const std::string& n) {
  return std::find(names.begin(), names.end(), n) != names.end();
}

/// Each parameter field of Owner, set by `<group>.<field>` through set_parameter, lands in
/// `slot(config)` (and reads back through get_parameter).
template <class Owner, class Slot>
int expect_settable(const std::string& group, Slot&& slot) {
  const std::vector<std::string> names = parameter_names();
  int count = 0;
  for_each_field<Owner>([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    if constexpr (std::is_same_v<T, double>) {
      const std::string name = group + "." + f.name;
      if (!f.is_parameter()) {
        EXPECT_FALSE(has_name(names, name)) << name;
        return;
      }
      ++count;
      EXPECT_TRUE(has_name(names, name)) << name;
      ScenarioConfig c;
      const double value = 0.75 * (slot(c).*(f.member)) + 0.125;  // a new value, inside the bound
      set_parameter(c, name, value);
      EXPECT_EQ(slot(c).*(f.member), value) << name;
      EXPECT_EQ(get_parameter(c, name), value) << name;
    }
  });
  return count;
}

// At least the fields of today (a new field adds to the counts, not a change to this test).
TEST(Fields, EveryNumberFieldIsAParameterThatSetsIt) {
  EXPECT_GE(expect_settable<VehicleParams>("vehicle", [](ScenarioConfig& c) -> VehicleParams& { return c.vehicle; }), 22);
  EXPECT_GE(expect_settable<VehicleParams>("vehicle", [](ScenarioConfig& c) -> VehicleParams& { return c.plant_vehicle; }), 22);
  EXPECT_GE(expect_settable<VehicleParams>("plant", [](ScenarioConfig& c) -> VehicleParams& { return c.plant_vehicle; }), 22);
  EXPECT_GE(expect_settable<Environment>("environment", [](ScenarioConfig& c) -> Environment& { return c.environment; }), 4);
  EXPECT_GE(expect_settable<Perturbation>("perturbation", [](ScenarioConfig& c) -> Perturbation& { return c.perturbation; }), 7);
  auto smc = [](ScenarioConfig& c) -> SlidingModeGains& { return c.controller.sliding_mode; };
  auto adaptive_smc = [](ScenarioConfig& c) -> SlidingModeGains& { return c.controller.adaptive.gains; };
  EXPECT_GE(expect_settable<SlidingModeGains>("controller", smc), 4);
  EXPECT_GE(expect_settable<SlidingModeGains>("controller", adaptive_smc), 4);
  EXPECT_GE(expect_settable<AdaptiveSettings>("controller", [](ScenarioConfig& c) -> AdaptiveSettings& { return c.controller.adaptive; }), 2);
  EXPECT_GE(expect_settable<FeedbackLinearizationGains>("controller", [](ScenarioConfig& c) -> FeedbackLinearizationGains& { return c.controller.feedback_linearization; }), 2);
  EXPECT_GE(expect_settable<PidGains>("controller", [](ScenarioConfig& c) -> PidGains& { return c.controller.pid; }), 4);
  ScenarioConfig c;
  EXPECT_THROW(set_parameter(c, "vehicle.thrust", 1.0), std::invalid_argument);
  EXPECT_THROW(set_parameter(c, "controller.delta_max", 0.3), std::invalid_argument);  // vehicle.delta_max
  EXPECT_THROW(set_parameter(c, "vehicle.no_such_field", 1.0), std::invalid_argument);
}

TEST(Fields, ParameterNamesListEachNameOnce) {
  std::vector<std::string> names = parameter_names();
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::adjacent_find(names.begin(), names.end()), names.end());
}

}  // namespace
}  // namespace hsuv
