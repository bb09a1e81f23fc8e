#include "hsuv/sea.hpp"

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <random>
#include <string>

#include "hsuv/fields.hpp"
#include "hsuv/params.hpp"

namespace hsuv {

namespace {

/// A uniform draw in [0, 1) from the top 53 bits (the same numbers on every platform, unlike
/// std::uniform_real_distribution).
double unit_draw(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

void SeaState::validate() const {
  using detail::throw_invalid;
  check_fields(*this);
  const int k = static_cast<int>(kind);
  if (k < 0 || k > 3) throw_invalid("SeaState.kind", "none, regular, jonswap or pierson_moskowitz", k);
  detail::require_non_negative("SeaState.height", height);
  detail::require_positive("SeaState.period", period);
  detail::require_finite("SeaState.gamma", gamma);
  if (gamma < 1.0) throw_invalid("SeaState.gamma", ">= 1", gamma);
  if (kind == Kind::PiersonMoskowitz && gamma != 1.0 && gamma != 3.3)
    throw_invalid("SeaState.gamma", "1 for a Pierson-Moskowitz sea (or leave it at its default)", gamma);
  if (components < 1 || components > 10000) throw_invalid("SeaState.components", "in [1, 10000]", components);
  if (direction != 1.0 && direction != -1.0)
    throw_invalid("SeaState.direction", "+1 (towards +y0) or -1 (towards -y0)", direction);
  detail::require_finite("SeaState.phase", phase);
  detail::require_finite("SeaState.time_offset", time_offset);
  if (std::isnan(depth) || !(depth > 0.0)) throw_invalid("SeaState.depth", "> 0 (inf = deep water)", depth);
  if (kind == Kind::Regular && height > 0.0) {
    // Linear theory describes waves well below their breaking steepness H / lambda = 1/7.
    const double omega = 2.0 * kPi / period;
    const double lambda = 2.0 * kPi / wave_number(omega, 9.80665, depth);
    if (height / lambda > 1.0 / 7.0)
      throw_invalid("SeaState.height", "< lambda / 7 = " + std::to_string(lambda / 7.0) +
                                           " m (a steeper wave breaks)", height);
  }
}

bool sea_state_code(int code, double& hs, double& tp) {
  //                          code:   2     3     4     5     6     7     8
  static const double kHs[] = {0.30, 0.88, 1.88, 3.25, 5.00, 7.50, 11.50};
  static const double kTp[] = {7.5, 7.5, 8.8, 9.7, 12.4, 15.0, 16.4};
  if (code < 2 || code > 8) return false;
  hs = kHs[code - 2];
  tp = kTp[code - 2];
  return true;
}

double wave_number(double omega, double g, double depth) {
  const double k_deep = omega * omega / g;
  if (std::isinf(depth)) return k_deep;
  // x tanh(x) = y with x = k h, y = omega^2 h / g: Newton from above the root (x tanh x is
  // convex and increasing, so the iterates fall monotonically onto it).
  const double y = k_deep * depth;
  double x = y < 1.0 ? std::sqrt(y) * (1.0 + y / 6.0) : y + 1.0;
  x = std::max(x, y);  // x >= the root: tanh < 1 means the root exceeds y
  for (int i = 0; i < 100; ++i) {
    const double t = std::tanh(x);
    const double f = x * t - y;
    const double df = t + x * (1.0 - t * t);
    const double dx = f / df;
    x -= dx;
    if (std::abs(dx) <= 4.0 * std::numeric_limits<double>::epsilon() * x) break;
  }
  return x / depth;
}

double jonswap_density(double omega, double hs, double tp, double gamma) {
  if (!(omega > 0.0)) return 0.0;
  const double wp = 2.0 * kPi / tp;
  const double r = wp / omega;
  const double pm = 5.0 / 16.0 * hs * hs * wp * wp * wp * wp / std::pow(omega, 5) * std::exp(-1.25 * r * r * r * r);
  if (gamma == 1.0) return pm;
  const double s = omega <= wp ? 0.07 : 0.09;
  const double peak = std::exp(-(omega - wp) * (omega - wp) / (2.0 * s * s * wp * wp));
  // 1 - 0.287 ln(gamma) keeps the spectrum's m0 within ~1 % of Hs^2 / 16 (the generated sea is
  // rescaled to Hs exactly).
  return (1.0 - 0.287 * std::log(gamma)) * pm * std::pow(gamma, peak);
}

Sea::Sea(const SeaState& state, double g) : state_(state) {
  state.validate();
  if (!state.active()) return;
  const double sign = state.direction;
  if (state.kind == SeaState::Kind::Regular) {
    const double omega = 2.0 * kPi / state.period;
    amplitude_ = {0.5 * state.height};
    omega_ = {omega};
    k_ = {sign * wave_number(omega, g, state.depth)};
    phi_ = {state.phase};
  } else {
    // Equal bins over [0.5, 4] omega_p (the spectrum outside carries < 0.5 % of m0), one
    // component per bin at a random frequency within it (no repetition of the record) and a
    // random phase; amplitudes sqrt(2 S dw), rescaled to sum a^2 / 2 = Hs^2 / 16 exactly.
    const double gamma = state.kind == SeaState::Kind::PiersonMoskowitz ? 1.0 : state.gamma;
    const double wp = 2.0 * kPi / state.period;
    const double lo = 0.5 * wp, hi = 4.0 * wp;
    const int n = state.components;
    const double dw = (hi - lo) / n;
    std::mt19937_64 rng(static_cast<std::uint64_t>(static_cast<std::uint32_t>(state.seed)));
    double m0 = 0.0;
    for (int i = 0; i < n; ++i) {
      const double omega = lo + (i + unit_draw(rng)) * dw;
      const double a = std::sqrt(2.0 * jonswap_density(omega, state.height, state.period, gamma) * dw);
      amplitude_.push_back(a);
      omega_.push_back(omega);
      k_.push_back(sign * wave_number(omega, g, state.depth));
      phi_.push_back(2.0 * kPi * unit_draw(rng) + state.phase);
      m0 += 0.5 * a * a;
    }
    const double scale = 0.25 * state.height / std::sqrt(m0);
    for (double& a : amplitude_) a *= scale;
  }
  // In increasing |k| (flow() stops at the first component decayed away).
  std::vector<std::size_t> order(amplitude_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return std::abs(k_[a]) < std::abs(k_[b]); });
  auto permuted = [&](const std::vector<double>& v) {
    std::vector<double> out;
    for (std::size_t i : order) out.push_back(v[i]);
    return out;
  };
  amplitude_ = permuted(amplitude_);
  omega_ = permuted(omega_);
  k_ = permuted(k_);
  phi_ = permuted(phi_);
  for (std::size_t i = 0; i < amplitude_.size(); ++i) {
    max_elevation_ += amplitude_[i];
    max_slope_ += amplitude_[i] * std::abs(k_[i]);
    max_rate_ += amplitude_[i] * omega_[i];
    max_slope_rate_ += amplitude_[i] * std::abs(k_[i]) * omega_[i];
    max_curvature_ += amplitude_[i] * k_[i] * k_[i];
  }
}

}  // namespace hsuv
