#include "hsuv/reference.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "hsuv/params.hpp"

namespace hsuv {

ReferenceModel ReferenceModel::from_wn_zeta(double wn, double zeta) {
  detail::require_positive("ReferenceModel.wn", wn);
  detail::require_positive("ReferenceModel.zeta", zeta);
  return ReferenceModel{wn * wn, 2.0 * zeta * wn};
}

ReferenceModel ReferenceModel::from_paper(double a1, double a2) {
  ReferenceModel r{std::abs(a1), std::abs(a2)};
  r.validate();
  return r;
}

void ReferenceModel::validate() const {
  detail::require_positive("ReferenceModel.k1", k1);
  detail::require_positive("ReferenceModel.k2", k2);
}

Command Command::sine(double amplitude, double frequency, double offset) {
  Command c;
  c.kind = Kind::Sine;
  c.amplitude = amplitude;
  c.frequency = frequency;
  c.offset = offset;
  c.validate();
  return c;
}

Command Command::step(double amplitude, double t0, double offset) {
  Command c;
  c.kind = Kind::Step;
  c.amplitude = amplitude;
  c.t0 = t0;
  c.offset = offset;
  c.validate();
  return c;
}

Command Command::smooth_step(double amplitude, double t0, double duration, double offset) {
  Command c;
  c.kind = Kind::SmoothStep;
  c.amplitude = amplitude;
  c.t0 = t0;
  c.duration = duration;
  c.offset = offset;
  c.validate();
  return c;
}

Command Command::table(std::vector<double> times, std::vector<double> values) {
  Command c;
  c.kind = Kind::Table;
  c.amplitude = 0.0;
  c.times = std::move(times);
  c.values = std::move(values);
  c.validate();
  return c;
}

Command Command::from_function(std::function<double(double)> f) {
  Command c;
  c.kind = Kind::Function;
  c.function = std::move(f);
  c.validate();
  return c;
}

double Command::value(double t) const {
  switch (kind) {
    case Kind::Sine: return offset + amplitude * std::sin(2.0 * kPi * frequency * t);
    case Kind::Step: return offset + (t >= t0 ? amplitude : 0.0);
    case Kind::SmoothStep: {
      const double u = std::clamp((t - t0) / duration, 0.0, 1.0);
      return offset + amplitude * u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    }
    case Kind::Table: {
      if (t <= times.front()) return offset + values.front();
      if (t >= times.back()) return offset + values.back();
      const auto hi = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin());
      const double w = (t - times[hi - 1]) / (times[hi] - times[hi - 1]);
      return offset + values[hi - 1] + w * (values[hi] - values[hi - 1]);
    }
    case Kind::Function: return offset + function(t);
  }
  return offset;
}

void Command::validate() const {
  detail::require_finite("Command.amplitude", amplitude);
  detail::require_finite("Command.offset", offset);
  detail::require_non_negative("Command.frequency", frequency);
  detail::require_finite("Command.t0", t0);
  if (kind == Kind::SmoothStep) detail::require_positive("Command.duration", duration);
  if (kind == Kind::Table) {
    if (times.empty() || times.size() != values.size())
      throw std::invalid_argument("Command.times and Command.values must be non-empty and of equal length");
    for (std::size_t i = 0; i < times.size(); ++i) {
      detail::require_finite("Command.times[" + std::to_string(i) + "]", times[i]);
      detail::require_finite("Command.values[" + std::to_string(i) + "]", values[i]);
      if (i > 0 && !(times[i] > times[i - 1]))
        detail::throw_invalid("Command.times[" + std::to_string(i) + "]", "strictly increasing", times[i]);
    }
  }
  if (kind == Kind::Function && !function) throw std::invalid_argument("Command.function must be callable");
}

}  // namespace hsuv
