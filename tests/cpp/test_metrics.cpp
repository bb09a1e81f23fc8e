// The metrics accumulator (hsuv/metrics.hpp): the metrics a run streams (SimulationResult::metrics),
// the replay of its log (compute_metrics) and a metrics-only run (no log) agree bit for bit with a
// straightforward two-pass computation from the finished log, on the paper's scenarios and on
// random runs through the surface; a metrics-only run's memory does not grow with t_end.
#include <gtest/gtest.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "hsuv/batch.hpp"
#include "hsuv/metrics.hpp"
#include "hsuv/scenario.hpp"

using namespace hsuv;

namespace {

/// The metrics by their definition (docs/scenarios.md), in two passes over a finished log: the
/// segment boundaries are known before the first row (first nose / tail event, else the CB
/// crossing), the settling window is min(settle_after, last time).
Metrics two_pass_metrics(const SimulationResult& r, double delta_max, double settle_band, double settle_after) {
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
  if (!std::isfinite(t_nose) && std::isfinite(m.exit_time)) t_nose = m.exit_time;
  if (!std::isfinite(t_tail) && std::isfinite(m.exit_time)) t_tail = m.exit_time;
  double sq[3] = {0, 0, 0}, span[3] = {0, 0, 0}, sq_all = 0, span_all = 0;
  double mx[3] = {0, 0, 0};
  auto segment = [&](double t) { return t < t_nose ? 0 : (t <= t_tail ? 1 : 2); };
  const double sat = (1.0 - 1e-9) * delta_max;
  const double window = std::min(settle_after, L(n - 1, column::t));
  std::vector<bool> defined(static_cast<std::size_t>(L.cols()), true);
  for (const auto& name : r.undefined_columns)
    for (std::size_t j = 0; j < r.columns.size() && j < defined.size(); ++j)
      if (r.columns[j] == name) defined[j] = false;
  double last_outside = 0.0;
  bool ever_outside = false;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = L(i, column::t), e = std::abs(L(i, column::e1)), d = L(i, column::delta_e);
    mx[segment(t)] = std::max(mx[segment(t)], e);
    m.max_e1 = std::max(m.max_e1, e);
    m.max_delta = std::max(m.max_delta, std::abs(d));
    if (t >= window) m.max_e1_settled = std::max(m.max_e1_settled, e);
    m.max_omega = std::max(m.max_omega, std::abs(L(i, column::omega)));
    m.max_theta_error = std::max(m.max_theta_error, std::abs(L(i, column::theta) - L(i, column::theta_c)));
    m.max_alpha = std::max(m.max_alpha, std::abs(L(i, column::alpha)));
    for (Eigen::Index j = 0; j < L.cols(); ++j)
      if (defined[static_cast<std::size_t>(j)] && !std::isfinite(L(i, j))) m.non_finite += 1.0;
    if (e > settle_band) {
      last_outside = t;
      ever_outside = true;
    }
    if (i == 0) continue;
    const double t0 = L(i - 1, column::t), h = t - t0;
    if (h <= 0.0) continue;
    const double e0 = L(i - 1, column::e1), e1v = L(i, column::e1);
    const double d0 = L(i - 1, column::delta_e);
    const double w = 0.5 * h * (e0 * e0 + e1v * e1v);
    const int seg = segment(0.5 * (t0 + t));
    sq[seg] += w;
    span[seg] += h;
    sq_all += w;
    span_all += h;
    m.control_effort += 0.5 * h * (d0 * d0 + d * d);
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

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b)); }

void expect_identical(const Metrics& a, const Metrics& b, const std::string& what) {
  const std::vector<std::string> names = Metrics::names();
  const std::vector<double> va = a.values(), vb = b.values();
  for (std::size_t i = 0; i < names.size(); ++i)
    EXPECT_TRUE(same_bits(va[i], vb[i])) << what << ": " << names[i] << " " << va[i] << " vs " << vb[i];
  for (int i = 0; i < 6; ++i)
    EXPECT_TRUE(same_bits(a.final_state[i], b.final_state[i])) << what << ": final_state[" << i << "]";
}

/// Which segment-boundary fallbacks a run exercises (for the coverage checks below).
struct Coverage {
  int runs = 0, crossed = 0, no_nose = 0, no_tail = 0, stopped = 0;
};

/// Runs c with the full log and metrics-only; every way of computing the metrics must agree.
void check_all_ways(const ScenarioConfig& c, const std::string& what, Coverage* cov = nullptr) {
  const Simulator sim = make_simulator(c);
  const SimulationResult full = sim.run(c.x0);
  const double band = 0.2 * kDegree;
  const Metrics reference = two_pass_metrics(full, c.plant_vehicle.delta_max, band, c.verdict.settle_after);
  expect_identical(full.metrics, reference, what + " (streamed)");
  expect_identical(compute_metrics(full, c.plant_vehicle.delta_max, band, c.verdict.settle_after), reference,
                   what + " (replay)");
  const SimulationResult lean = run_for_metrics(c, band);
  EXPECT_EQ(lean.log.rows(), 0) << what;
  EXPECT_EQ(lean.status, full.status) << what;
  EXPECT_EQ(lean.message, full.message) << what;
  ASSERT_EQ(lean.events.size(), full.events.size()) << what;
  for (std::size_t i = 0; i < full.events.size(); ++i) {
    EXPECT_EQ(lean.events[i].name, full.events[i].name) << what;
    EXPECT_TRUE(same_bits(lean.events[i].t, full.events[i].t)) << what;
  }
  expect_identical(lean.metrics, reference, what + " (metrics only)");
  if (cov != nullptr) {
    ++cov->runs;
    bool nose = false, tail = false;
    for (const auto& e : full.events) {
      nose |= e.name == "nose_reaches_surface";
      tail |= e.name == "tail_leaves_surface";
    }
    const bool crossed = std::isfinite(reference.exit_time);
    cov->crossed += crossed;
    cov->no_nose += crossed && !nose;
    cov->no_tail += crossed && !tail;
    cov->stopped += !full.ok();
  }
}

}  // namespace

TEST(Metrics, PaperScenariosAllWaysIdentical) {
  for (const ScenarioConfig& base : {scenarios::paper_fig2(), scenarios::paper_fig3()}) {
    ScenarioConfig c = base;
    check_all_ways(c, "paper rk4");
    c.options.integrator = IntegratorKind::Dopri5;
    check_all_ways(c, "paper dopri5");
    c.options.t_eval.clear();
    for (int k = 0; k <= 200; ++k) c.options.t_eval.push_back(0.05 * k);
    check_all_ways(c, "paper dopri5 t_eval");
    c = base;
    c.model.exit_model = ExitModel::Switch;
    check_all_ways(c, "paper switch");
    c = base;
    c.verdict.settle_after = 20.0;  // the run ends before the window: judged on its last row
    check_all_ways(c, "paper settle_after > t_end");
  }
}

TEST(Metrics, RandomRunsThroughTheSurfaceAllWaysIdentical) {
  std::mt19937_64 rng(20261215);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Coverage cov;
  const ControllerKind kinds[] = {ControllerKind::AdaptiveBackstepping, ControllerKind::SlidingMode,
                                  ControllerKind::FeedbackLinearization, ControllerKind::Pid,
                                  ControllerKind::OpenLoop};
  for (int i = 0; i < 200; ++i) {
    ScenarioConfig c = scenarios::paper_fig2();
    c.controller.kind = kinds[i % 5];
    c.controller.open_loop_elevator = uniform(-0.1, 0.1);
    c.model.exit_model = (i / 5) % 2 == 0 ? ExitModel::WettedLength : ExitModel::Switch;
    c.options.integrator = (i / 10) % 2 == 0 ? IntegratorKind::Rk4 : IntegratorKind::Dopri5;
    if (i % 7 == 3) c.options.control_period = 0.004;
    if (i % 11 == 5) {
      c.options.t_eval.clear();
      c.options.t_end = 2.0;
      for (int k = 0; k <= 80; ++k) c.options.t_eval.push_back(0.025 * k);
    } else {
      c.options.t_end = uniform(0.2, 3.0);
    }
    const double theta = uniform(0.05, 1.2);
    const double half = 0.5 * c.plant_vehicle.L * std::cos(theta);
    // From deep enough to cross whole, to the nose (or the CB) already out at the start.
    c.x0 << uniform(15.0, 45.0), uniform(-0.05, 0.05), uniform(-0.2, 0.2), theta, uniform(-2.5 * half, 0.5 * half),
        0.0;
    c.command = Command::sine(uniform(0.0, 10.0) * kDegree, uniform(0.05, 1.0), theta);
    c.verdict.settle_after = uniform(0.0, 3.0);
    c.validate();
    check_all_ways(c, "random run " + std::to_string(i), &cov);
  }
  // The special cases were met (else the test proves less than it says).
  EXPECT_GT(cov.crossed, 10);
  EXPECT_GT(cov.no_nose, 0);
  EXPECT_GT(cov.no_tail, 0);
  std::printf("random runs: %d, crossed %d, no nose event %d, no tail event %d, stopped early %d\n", cov.runs,
              cov.crossed, cov.no_nose, cov.no_tail, cov.stopped);
}

TEST(Metrics, NonFiniteValuesAreCountedAlike) {
  // A command that turns NaN, and one so large that a row's values overflow their sum while
  // each is finite: the streamed count (a sum per row, then the count) is the log's count.
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e308}) {
    ScenarioConfig c = scenarios::paper_fig2();
    c.options.t_end = 1.0;
    c.command = Command::from_function([bad](double t) { return t < 0.5 ? 0.1 : bad; });
    const SimulationResult r = make_simulator(c).run(c.x0);
    const Metrics ref = two_pass_metrics(r, c.plant_vehicle.delta_max, 0.2 * kDegree, c.verdict.settle_after);
    expect_identical(r.metrics, ref, "command " + std::to_string(bad));
    if (!std::isfinite(bad)) EXPECT_GT(ref.non_finite, 0.0);
    check_all_ways(c, "command " + std::to_string(bad));
  }
}

TEST(Metrics, AccumulatorReplaysEventsFirstOrInterleaved) {
  // Giving the events before the rows (a replay) or when they happen (a run) is the same.
  const ScenarioConfig c = scenarios::paper_fig2();
  const SimulationResult r = make_simulator(c).run(c.x0);
  MetricsSettings s;
  s.delta_max = c.plant_vehicle.delta_max;
  MetricsAccumulator interleaved(s);
  std::size_t next = 0;
  const auto& L = r.log;
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    const double t = L(i, column::t);
    while (next < r.events.size() && r.events[next].t <= t) {
      const auto& e = r.events[next++];
      const int k = e.name.find("nose") != std::string::npos ? kCrossNose
                    : e.name.find("tail") != std::string::npos ? kCrossTail : kCrossCentre;
      interleaved.event(k, e.direction, e.t, e.state[0]);
    }
    double nf = 0.0;
    for (Eigen::Index j = 0; j < L.cols(); ++j)
      if (!std::isfinite(L(i, j)) && r.columns[j] != "s" && r.columns[j] != "lyapunov") nf += 1.0;
    interleaved.row(t, L(i, column::e1), L(i, column::delta_e), L(i, column::omega), L(i, column::theta),
                    L(i, column::theta_c), L(i, column::alpha), nf);
  }
  const auto last = L.row(L.rows() - 1);
  Vector6 x;
  x << last[column::v], last[column::alpha], last[column::omega], last[column::theta], last[column::x0], last[column::y0];
  expect_identical(interleaved.finish(0, last[column::t], x), compute_metrics(r, c.plant_vehicle.delta_max), "interleaved");
}

TEST(Metrics, ForEachFieldVisitsEveryMemberOnce) {
  MetricsAccumulator a;
  int n = 0;
  a.for_each_field([&](double& f) {
    f = static_cast<double>(++n);
  });
  EXPECT_EQ(n, MetricsAccumulator::kFieldCount);
  EXPECT_EQ(sizeof(MetricsAccumulator), sizeof(double) * MetricsAccumulator::kFieldCount);  // no member missed
  // A copy field by field (how a lane moves in and out of a batch accumulator) is the same state.
  MetricsAccumulator b;
  MetricsAccumulator::for_each_field_of([](double& from, double& to) { to = from; }, a, b);
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
}

TEST(Metrics, ReplayRejectsDecreasingTime) {
  const ScenarioConfig c = scenarios::paper_fig2();
  SimulationResult r = make_simulator(c).run(c.x0);
  r.log(5, column::t) = r.log(3, column::t);
  EXPECT_THROW(compute_metrics(r, c.plant_vehicle.delta_max), std::invalid_argument);
}

TEST(Metrics, ABatchWithoutGridEqualsRunsAlone) {
  // The batch's scalar path runs metrics-only; its rows are the metrics of each run's full log.
  const ScenarioConfig base = scenarios::paper_fig3();
  RowMatrix values(3, 1);
  values << 18.0, 22.0, 26.0;
  BatchOptions o;
  o.engine = "scalar";
  o.num_threads = 2;
  const BatchResult b = run_batch(base, {"x0.v"}, values, o);
  for (int i = 0; i < 3; ++i) {
    ScenarioConfig c = base;
    set_parameter(c, "x0.v", values(i, 0));
    const SimulationResult r = make_simulator(c).run(c.x0);
    const std::vector<double> expected =
        two_pass_metrics(r, c.plant_vehicle.delta_max, o.settle_band, c.verdict.settle_after).values();
    for (std::size_t k = 0; k < expected.size(); ++k)
      EXPECT_TRUE(same_bits(b.metrics(i, static_cast<Eigen::Index>(k)), expected[k])) << b.metric_names[k];
  }
}

TEST(Metrics, MaxLogRowsBoundsOnlyALog) {
  ScenarioConfig c = scenarios::paper_fig2();
  c.options.max_log_rows = 100;  // 10 s at 1 ms is 10,000 rows
  Simulator full = make_simulator(c);
  const SimulationResult stopped = full.run(c.x0);
  EXPECT_EQ(stopped.status, IntegrationStatus::StoppedBySystem);
  EXPECT_NE(stopped.message.find("max_log_rows"), std::string::npos) << stopped.message;
  Simulator lean = make_simulator(c);
  lean.options().log = LogMode::MetricsOnly;
  const SimulationResult done = lean.run(c.x0);
  EXPECT_TRUE(done.ok()) << done.message;
  EXPECT_DOUBLE_EQ(done.metrics.t_final, c.options.t_end);
  // DOPRI5 without t_eval: the bound on its rows is checked before the run for a log only.
  c.options.integrator = IntegratorKind::Dopri5;
  c.options.max_step = 0.01;
  EXPECT_THROW(c.options.validate(), std::invalid_argument);
  c.options.log = LogMode::MetricsOnly;
  EXPECT_NO_THROW(c.options.validate());
}

#if defined(__GLIBC__)
namespace {

/// The heap in use (glibc: the arenas and the mmap'ed blocks, so Eigen's allocations count).
double heap_in_use() {
  const struct mallinfo2 mi = mallinfo2();
  return static_cast<double>(mi.uordblks + mi.hblkhd);
}

/// The most heap in use above the start while a run is in flight (sampled from the run's
/// interrupt poll, every few steps), and the heap still held by its result.
struct HeapProbe {
  double start = 0.0, peak = 0.0;
  static bool poll(void* self) {
    auto* p = static_cast<HeapProbe*>(self);
    p->peak = std::max(p->peak, heap_in_use() - p->start);
    return false;
  }
};

double peak_heap_of_run(const ScenarioConfig& c, bool metrics_only) {
  HeapProbe probe;
  probe.start = heap_in_use();
  Interrupt interrupt(&HeapProbe::poll, &probe, std::chrono::steady_clock::duration::zero());
  Simulator sim = make_simulator(c);
  if (metrics_only) sim.options().log = LogMode::MetricsOnly;
  const SimulationResult r = sim.run(c.x0, nullptr, &interrupt);
  EXPECT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.log.rows() == 0, metrics_only);
  HeapProbe::poll(&probe);
  return probe.peak;
}

}  // namespace

TEST(Metrics, MetricsOnlyMemoryDoesNotGrowWithTEnd) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer's allocator does not report to mallinfo2 (the Release build runs this test)";
#endif
  // Deep under the surface (no events) at 1 ms: 10 s = 10,000 steps, 100 s = 100,000 steps.
  ScenarioConfig c = scenarios::paper_fig2();
  c.x0[4] = -1.0e4;
  c.options.t_end = 10.0;
  const double full_short = peak_heap_of_run(c, false), lean_short = peak_heap_of_run(c, true);
  c.options.t_end = 100.0;
  const double full_long = peak_heap_of_run(c, false), lean_long = peak_heap_of_run(c, true);
  // The probe sees the log: a full run's memory grows with t_end (about 10,000 rows x 8 bytes x
  // 23 columns per 10 s) ...
  EXPECT_GT(full_long, 5.0 * full_short);
  EXPECT_GT(full_short, 1.0e6);
  // ... a metrics-only run's does not, and is small.
  EXPECT_LE(lean_long, lean_short + 4096.0);
  EXPECT_LT(lean_long, 64.0 * 1024.0);
  RecordProperty("peak_heap_full_10s", std::to_string(full_short));
  RecordProperty("peak_heap_full_100s", std::to_string(full_long));
  RecordProperty("peak_heap_metrics_only_10s", std::to_string(lean_short));
  RecordProperty("peak_heap_metrics_only_100s", std::to_string(lean_long));
  std::printf("peak heap of a run in flight [bytes]: full 10 s %.0f, 100 s %.0f; metrics only 10 s %.0f, 100 s %.0f\n",
              full_short, full_long, lean_short, lean_long);
}
#endif  // __GLIBC__ (mallinfo2)

// The batch instance: W runs side by side, one lane each (as the lanes kernel uses it). Each lane
// must compute exactly the double instance's bits, its own settings and events included.
TEST(Metrics, BatchLanesEqualTheDoubleInstance) {
  constexpr int W = 4;
  using B = Batch<W>;
  std::vector<SimulationResult> runs;
  std::vector<MetricsSettings> settings;
  for (int l = 0; l < W; ++l) {
    ScenarioConfig c = l % 2 == 0 ? scenarios::paper_fig2() : scenarios::paper_fig3();
    c.x0[0] = 18.0 + 3.0 * l;
    c.plant_vehicle.delta_max = (20.0 + 5.0 * l) * kDegree;
    if (l == 2) {  // ends inside the crossing: no tail event, split at the CB crossing
      const SimulationResult whole = make_simulator(c).run(c.x0);
      double t_cb = 0.0, t_tail = 0.0;
      for (const auto& e : whole.events) {
        if (e.name == "cb_crosses_surface") t_cb = e.t;
        if (e.name == "tail_leaves_surface") t_tail = e.t;
      }
      ASSERT_LT(t_cb, t_tail);
      c.options.t_end = 0.5 * (t_cb + t_tail);
    }
    if (l == 3) {  // starts with the nose out of the water: no nose event
      c.x0[3] = 0.5;
      c.x0[4] = -0.2 * c.plant_vehicle.L * std::cos(0.5);
      c.command = Command::sine(2.0 * kDegree, 0.2, 0.5);
    }
    runs.push_back(make_simulator(c).run(c.x0));
    MetricsSettings s;
    s.delta_max = c.plant_vehicle.delta_max;
    s.settle_after = 2.0 + l;
    settings.push_back(s);
  }
  Eigen::Index n = runs[0].log.rows();
  for (const auto& r : runs) n = std::min(n, r.log.rows());
  // Pack W double accumulators (own settings) into one batch accumulator; the events are given
  // as they happen, to a lane moved out and back in (as the kernel does at the surface).
  MetricsAccumulatorT<B> batch;
  std::vector<MetricsAccumulator> one(W);
  for (int l = 0; l < W; ++l) {
    one[l].reset(settings[l]);
    MetricsAccumulatorT<B>::for_each_field_of([&](B& b, double& d) { b.set(l, d); }, batch, one[l]);
  }
  std::vector<std::size_t> next_event(W, 0);
  auto events_until = [&](int l, double t) {
    const auto& ev = runs[l].events;
    if (next_event[l] >= ev.size() || ev[next_event[l]].t > t) return;
    MetricsAccumulator lane;
    MetricsAccumulatorT<B>::for_each_field_of([&](B& b, double& d) { d = b[l]; }, batch, lane);
    for (; next_event[l] < ev.size() && ev[next_event[l]].t <= t; ++next_event[l]) {
      const SurfaceEvent& e = ev[next_event[l]];
      const int k = e.name.find("nose") != std::string::npos ? kCrossNose
                    : e.name.find("tail") != std::string::npos ? kCrossTail : kCrossCentre;
      lane.event(k, e.direction, e.t, e.state[0]);
      one[l].event(k, e.direction, e.t, e.state[0]);
    }
    MetricsAccumulatorT<B>::for_each_field_of([&](B& b, double& d) { b.set(l, d); }, batch, lane);
  };
  auto column_batch = [&](Eigen::Index i, int col) {
    B x;
    for (int l = 0; l < W; ++l) x.set(l, runs[l].log(i, col));
    return x;
  };
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int l = 0; l < W; ++l) events_until(l, runs[l].log(i, column::t));
    B nf(0.0);
    for (int l = 0; l < W; ++l) nf.set(l, static_cast<double>(l % 2) * static_cast<double>(i % 3 == 0));
    batch.row(column_batch(i, column::t), column_batch(i, column::e1), column_batch(i, column::delta_e),
              column_batch(i, column::omega), column_batch(i, column::theta), column_batch(i, column::theta_c),
              column_batch(i, column::alpha), nf);
    for (int l = 0; l < W; ++l) {
      const auto& L = runs[l].log;
      one[l].row(L(i, column::t), L(i, column::e1), L(i, column::delta_e), L(i, column::omega), L(i, column::theta),
                 L(i, column::theta_c), L(i, column::alpha), nf[l]);
    }
  }
  EXPECT_NE(batch.split_open[2], 0.0);  // the lanes split at the CB crossing were met
  EXPECT_NE(batch.split_open[3], 0.0);
  for (int l = 0; l < W; ++l) {
    MetricsAccumulator lane;
    MetricsAccumulatorT<B>::for_each_field_of([&](B& b, double& d) { d = b[l]; }, batch, lane);
    EXPECT_EQ(std::memcmp(&lane, &one[l], sizeof lane), 0) << "lane " << l;
    const auto& L = runs[l].log;
    Vector6 x = Vector6::Zero();
    expect_identical(lane.finish(0, L(n - 1, column::t), x), one[l].finish(0, L(n - 1, column::t), x),
                     "lane " + std::to_string(l));
  }
}
