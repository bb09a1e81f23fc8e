// The metrics of a run (docs/scenarios.md, "Metrics") and the one accumulator that computes them,
// streaming one log row at a time.
//
// MetricsAccumulatorT<T> is written once for the scalar type T: T = double for a single run (the
// closed loop feeds it as it logs, compute_metrics replays a finished log through it) and T = a
// batch type for the lanes kernel (one lane per run). Its row update is branch-free and uses only
// arithmetic, comparisons and math::select / max / abs / mask_not, so every lane of a batch
// computes exactly the bits of the double instance. Surface events are rare and handled per run
// (T = double, or one lane moved out with for_each_field).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "hsuv/model.hpp"
#include "hsuv/scalar.hpp"

namespace hsuv {

/// Metrics of a run (docs/scenarios.md). Before / during / after split the run at
/// the first nose_reaches_surface and tail_leaves_surface events (no crossing: all "before").
/// RMS values are time-weighted (trapezoid), so they do not depend on the output grid density.
struct Metrics {
  double rms_e1 = 0.0, max_e1 = 0.0;                ///< whole run [rad]
  double rms_e1_before = 0.0, max_e1_before = 0.0;  ///< submerged, before the nose reaches the surface
  double rms_e1_during = 0.0, max_e1_during = 0.0;  ///< crossing
  double rms_e1_after = 0.0, max_e1_after = 0.0;    ///< after the tail leaves the water
  double settling_time = std::numeric_limits<double>::quiet_NaN();  ///< last time |e1| > band, or 0 [s]
  double control_effort = 0.0;  ///< integral of delta_e^2 dt [rad^2 s]
  double chattering = 0.0;      ///< total variation of delta_e [rad]
  double time_saturated = 0.0;  ///< time with |delta_e| >= (1 - 1e-9) delta_max [s]
  double max_delta = 0.0;       ///< max |delta_e| [rad]
  double exit_time = std::numeric_limits<double>::quiet_NaN();   ///< CB crossing [s]
  double exit_speed = std::numeric_limits<double>::quiet_NaN();  ///< v at the CB crossing [m/s]
  double t_final = 0.0;         ///< time reached [s]
  /// max |e1| from VerdictBounds::settle_after on (from the last row if the run ends before) [rad]
  double max_e1_settled = 0.0;
  double max_omega = 0.0;        ///< max |omega| [rad/s]
  double max_theta_error = 0.0;  ///< max |theta - theta_c| [rad]
  /// max |alpha| [rad]: beyond pi/2 the flow meets the hull from behind (outside the linear
  /// hydrodynamics' range)
  double max_alpha = 0.0;
  /// Number of non-finite values in the log (the columns the law defines; see
  /// SimulationResult::undefined_columns) and in the final state.
  double non_finite = 0.0;
  int status = 0;               ///< IntegrationStatus as an int (0 = success)
  Vector6 final_state = Vector6::Zero();

  /// Names of the scalar fields, in the order of `values()`.
  static std::vector<std::string> names();
  std::vector<double> values() const;
};

/// What the metrics of a run are measured against.
struct MetricsSettings {
  double delta_max = 30.0 * kDegree;    ///< the elevator limit of time_saturated [rad]
  double settle_band = 0.2 * kDegree;   ///< band of settling_time [rad]
  double settle_after = 6.0;            ///< start of the window of max_e1_settled [s] (VerdictBounds::settle_after)

  void validate() const {
    if (!(delta_max > 0.0) || std::isinf(delta_max))
      throw std::invalid_argument("MetricsSettings.delta_max must be finite and > 0 (got " + std::to_string(delta_max) + ")");
    if (!(settle_band > 0.0))
      throw std::invalid_argument("MetricsSettings.settle_band must be > 0 (got " + std::to_string(settle_band) + ")");
    if (std::isnan(settle_after))
      throw std::invalid_argument("MetricsSettings.settle_after must not be NaN");
  }
};

/// The surface crossings the metrics use (the index of a SurfaceEvent's kind; rising = +1).
enum MetricsCrossing : int { kCrossNose = 0, kCrossCentre = 1, kCrossTail = 2 };

/// Streams the metrics of one run (T = double) or of one run per lane (T = a batch type).
///
/// Feed the log rows in time order with row(), the surface events with event() (T = double) as
/// they happen, then finish(). A replay may give all events first: the result is the same.
///
/// The before / during / after split is at the first nose and tail events, or at the CB crossing
/// for a run that has one but no nose (it started with the nose out) or no tail event (it ended
/// inside the crossing). Which applies is only known at the end, so the segment sums are kept for
/// the four choices of the two boundaries and finish() takes the right one. Choice 0 (the nose and
/// tail events) is always kept. The others equal it bit for bit until the CB crossing (their
/// boundaries are all still infinite, or they are dead: a nose or tail event was seen), so the
/// CB crossing event copies choice 0 into them and only from then on, while a nose or tail event
/// is still missing, are they updated (`split_open`: a row of a batch skips them unless some
/// lane's split is open, and then updates only those lanes, so a lane's state is always the
/// double instance's).
template <class T>
struct MetricsAccumulatorT {
  using Mask = math::Mask<T>;
  static constexpr int kSplits = 4;  ///< bit 0: the nose boundary is the CB crossing; bit 1: the tail boundary is

  // Settings.
  T saturated_from;  ///< (1 - 1e-9) delta_max: |delta_e| at or above it counts as saturated
  T settle_band;
  T settle_after;
  // Boundaries known so far (inf until the event), and the CB crossing.
  T t_nose, t_tail, t_centre;
  T exit_time, exit_speed;  ///< NaN until the first CB crossing
  // The previous row.
  T has_previous;  ///< 0 before the first row, 1 after
  T t_previous, e1_previous, delta_previous;
  // Whole run.
  T e1_square_integral, duration;
  T max_e1, max_delta, control_effort, time_saturated, chattering;
  T last_outside;                ///< last time |e1| > settle_band (0 if never: the settling time)
  T max_e1_settled;              ///< over the rows at t >= settle_after
  T t_latest, max_e1_latest;     ///< over the rows at the latest time (a run that ends before settle_after)
  T max_omega, max_theta_error, max_alpha, non_finite;
  T split_open;  ///< 1 while the CB crossing is seen and a nose or tail event is not: choices 1-3 are live
  /// Per split choice, per segment (before, during, after): the integral of e1^2, the duration,
  /// the max |e1|.
  T segment_square[kSplits][3], segment_duration[kSplits][3], segment_max[kSplits][3];

  MetricsAccumulatorT() : MetricsAccumulatorT(MetricsSettings{}) {}
  explicit MetricsAccumulatorT(const MetricsSettings& s) { reset(s); }

  void reset(const MetricsSettings& s) {
    for_each_field([](T& f) { f = math::splat<T>(0.0); });
    const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
    saturated_from = math::splat<T>((1.0 - 1e-9) * s.delta_max);
    settle_band = math::splat<T>(s.settle_band);
    settle_after = math::splat<T>(s.settle_after);
    t_nose = t_tail = t_centre = math::splat<T>(inf);
    exit_time = exit_speed = math::splat<T>(nan);
    t_latest = math::splat<T>(-inf);
  }

  /// One log row: time, e1 = theta - z1r, the applied elevator, omega, theta, theta_c, the flow
  /// angle alpha, and how many of the row's (defined) values are not finite.
  /// (Forced inline: with a batch type in its signature it must be compiled inside the caller's
  /// target clone.)
  HSUV_INLINE void row(T t, T e1, T delta_e, T omega, T theta, T theta_c, T alpha, T non_finite_values) {
    using math::select;
    const T zero = math::splat<T>(0.0);
    const T e = math::abs(e1);
    const auto max_into = [](T& m, const T& x) HSUV_LAMBDA { m = math::max(m, x); };
    // (std::max keeps its first argument for a NaN second one: NaN rows count in non_finite.)
    max_into(max_e1, e);
    max_into(max_delta, math::abs(delta_e));
    max_e1_settled = select(t >= settle_after, math::max(max_e1_settled, e), max_e1_settled);
    const Mask same_time = t == t_latest, later = t_latest < t;
    max_e1_latest = select(later, math::max(zero, e), select(same_time, math::max(max_e1_latest, e), max_e1_latest));
    t_latest = select(later, t, t_latest);
    max_into(max_omega, math::abs(omega));
    max_into(max_theta_error, math::abs(theta - theta_c));
    max_into(max_alpha, math::abs(alpha));
    non_finite = non_finite + non_finite_values;
    const Mask outside = e > settle_band;
    last_outside = select(outside, t, last_outside);

    // The interval from the previous row (none at a jump row: same time); the elevator is held
    // over each step, so the previous row's value acted on the interval.
    const Mask has = has_previous != zero;
    const T h = t - t_previous;
    const Mask interval = has & math::mask_not(h <= zero);
    const T square = select(interval, 0.5 * h * (e1_previous * e1_previous + e1 * e1), zero);
    const T span = select(interval, h, zero);
    const T t_mid = 0.5 * (t_previous + t);
    e1_square_integral = e1_square_integral + square;
    duration = duration + span;
    control_effort = control_effort + select(interval, 0.5 * h * (delta_previous * delta_previous + delta_e * delta_e), zero);
    time_saturated = time_saturated + select(interval & (math::abs(delta_previous) >= saturated_from), h, zero);
    chattering = chattering + select(has, math::abs(delta_e - delta_previous), zero);

    const Mask open = split_open != zero;
    segments<false>(0, t_nose, t_tail, t, t_mid, e, square, span, open);
    if (math::any(open)) {  // and only in the runs (lanes) whose split is open
      segments<true>(1, t_centre, t_tail, t, t_mid, e, square, span, open);
      segments<true>(2, t_nose, t_centre, t, t_mid, e, square, span, open);
      segments<true>(3, t_centre, t_centre, t, t_mid, e, square, span, open);
    }
    t_previous = t;
    e1_previous = e1;
    delta_previous = delta_e;
    has_previous = math::splat<T>(1.0);
  }

  /// Split choice k (boundaries tn, tt): a row by its time, an interval by its midpoint; Masked:
  /// only where `live`.
  template <bool Masked>
  HSUV_INLINE void segments(int k, const T& tn, const T& tt, const T& t, const T& t_mid, const T& e, const T& square,
                            const T& span, const Mask& live) {
    using math::select;
    const T zero = math::splat<T>(0.0);
    Mask before = t < tn, not_after = t <= tt;
    Mask during = math::mask_not(before) & not_after, after = math::mask_not(before) & math::mask_not(not_after);
    Mask mid_before = t_mid < tn, mid_not_after = t_mid <= tt;
    Mask mid_during = math::mask_not(mid_before) & mid_not_after;
    Mask mid_after = math::mask_not(mid_before) & math::mask_not(mid_not_after);
    if constexpr (Masked) {
      before = before & live;
      during = during & live;
      after = after & live;
      mid_before = mid_before & live;
      mid_during = mid_during & live;
      mid_after = mid_after & live;
    } else {
      (void)live;
    }
    T* mx = segment_max[k];
    mx[0] = select(before, math::max(mx[0], e), mx[0]);
    mx[1] = select(during, math::max(mx[1], e), mx[1]);
    mx[2] = select(after, math::max(mx[2], e), mx[2]);
    T* sq = segment_square[k];
    T* sp = segment_duration[k];
    sq[0] = sq[0] + select(mid_before, square, zero);
    sq[1] = sq[1] + select(mid_during, square, zero);
    sq[2] = sq[2] + select(mid_after, square, zero);
    sp[0] = sp[0] + select(mid_before, span, zero);
    sp[1] = sp[1] + select(mid_during, span, zero);
    sp[2] = sp[2] + select(mid_after, span, zero);
  }

  /// A surface event (T = double): `crossing` a MetricsCrossing, `direction` +1 rising, `v` the
  /// speed at the event [m/s]. Only rising nose / CB / tail events count.
  void event(int crossing, int direction, double t, double v) {
    static_assert(std::is_same_v<T, double>, "events are handled per run: move the lane out (for_each_field)");
    if (direction <= 0) return;
    if (crossing == kCrossNose) t_nose = std::min(t_nose, t);
    if (crossing == kCrossTail) t_tail = std::min(t_tail, t);
    if (crossing == kCrossCentre && std::isnan(exit_time)) {
      exit_time = t;
      exit_speed = v;
      t_centre = t;
      for (int k = 1; k < kSplits; ++k)
        for (int s = 0; s < 3; ++s) {
          segment_square[k][s] = segment_square[0][s];
          segment_duration[k][s] = segment_duration[0][s];
          segment_max[k][s] = segment_max[0][s];
        }
    }
    split_open = std::isfinite(t_centre) && !(std::isfinite(t_nose) && std::isfinite(t_tail)) ? 1.0 : 0.0;
  }

  /// The metrics (T = double): `t_final` and `final_state` (public order) are the last row's;
  /// `status` an IntegrationStatus as an int. A run without rows has the default metrics.
  Metrics finish(int status, double t_final, const Vector6& final_state) const {
    static_assert(std::is_same_v<T, double>, "finish a lane moved out (for_each_field)");
    Metrics m;
    m.status = status;
    if (!(has_previous != 0.0)) return m;
    auto rms = [](double s, double span) { return span > 0.0 ? std::sqrt(s / span) : 0.0; };
    const bool crossed = std::isfinite(exit_time);
    const int k = (crossed && !std::isfinite(t_nose) ? 1 : 0) | (crossed && !std::isfinite(t_tail) ? 2 : 0);
    m.rms_e1 = rms(e1_square_integral, duration);
    m.rms_e1_before = rms(segment_square[k][0], segment_duration[k][0]);
    m.rms_e1_during = rms(segment_square[k][1], segment_duration[k][1]);
    m.rms_e1_after = rms(segment_square[k][2], segment_duration[k][2]);
    m.max_e1 = max_e1;
    m.max_e1_before = segment_max[k][0];
    m.max_e1_during = segment_max[k][1];
    m.max_e1_after = segment_max[k][2];
    m.settling_time = last_outside;
    m.control_effort = control_effort;
    m.chattering = chattering;
    m.time_saturated = time_saturated;
    m.max_delta = max_delta;
    m.exit_time = exit_time;
    m.exit_speed = exit_speed;
    m.t_final = t_final;
    // A run that ends before the settling window is judged on its last row(s).
    m.max_e1_settled = t_final < settle_after ? max_e1_latest : max_e1_settled;
    m.max_omega = max_omega;
    m.max_theta_error = max_theta_error;
    m.max_alpha = max_alpha;
    m.non_finite = non_finite;
    m.final_state = final_state;
    return m;
  }

  /// Calls f(field_of_a, field_of_b, ...) for every member of the accumulators, in one fixed
  /// order (so one lane moves between a batch accumulator and a double one:
  /// `for_each_field_of([&](auto& batch, double& lane) { lane = batch[l]; }, group, one)`).
  template <class F, class... A>
  static void for_each_field_of(F&& f, A&... a) {
    f(a.saturated_from...);
    f(a.settle_band...);
    f(a.settle_after...);
    f(a.t_nose...);
    f(a.t_tail...);
    f(a.t_centre...);
    f(a.exit_time...);
    f(a.exit_speed...);
    f(a.has_previous...);
    f(a.t_previous...);
    f(a.e1_previous...);
    f(a.delta_previous...);
    f(a.e1_square_integral...);
    f(a.duration...);
    f(a.max_e1...);
    f(a.max_delta...);
    f(a.control_effort...);
    f(a.time_saturated...);
    f(a.chattering...);
    f(a.last_outside...);
    f(a.max_e1_settled...);
    f(a.t_latest...);
    f(a.max_e1_latest...);
    f(a.max_omega...);
    f(a.max_theta_error...);
    f(a.max_alpha...);
    f(a.non_finite...);
    f(a.split_open...);
    for (int k = 0; k < kSplits; ++k)
      for (int s = 0; s < 3; ++s) {
        f(a.segment_square[k][s]...);
        f(a.segment_duration[k][s]...);
        f(a.segment_max[k][s]...);
      }
  }
  static constexpr int kFieldCount = 28 + kSplits * 3 * 3;

  /// Calls f(T&) for every member, in the order of for_each_field_of.
  template <class F>
  void for_each_field(F&& f) {
    for_each_field_of(f, *this);
  }
};

using MetricsAccumulator = MetricsAccumulatorT<double>;

}  // namespace hsuv
