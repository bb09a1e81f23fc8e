// Runs end in bounded time with a truthful status: non-finite derivatives, step-size collapse
// (stall detection), interruption, up-front budgets, no right-hand side past t_end, and batch
// workers that never let an exception out. Mirrored by tests/python/test_hardening.py.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <stdexcept>
#include <thread>

#include "hsuv/batch.hpp"
#include "hsuv/integrators.hpp"
#include "hsuv/lanes.hpp"
#include "hsuv/scenario.hpp"

using namespace hsuv;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

StateVector vec(std::initializer_list<double> v) {
  StateVector x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double e : v) x[i++] = e;
  return x;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// A derivative that is NaN at the start: no step size can help, DOPRI5 says so at once (it used
// to loop for ever on the NaN starting step).
TEST(Hardening, Dopri5NonFiniteDerivativeAtStart) {
  for (const double bad : {kNaN, std::numeric_limits<double>::infinity()}) {
    FunctionSystem sys(2, [bad](double, const StateVector&, StateVector& dx) {
      dx[0] = bad;
      dx[1] = 1.0;
    });
    const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({1.0, 0.0}), 1.0, StepperOptions{});
    EXPECT_EQ(sol.result.status, IntegrationStatus::NonFiniteState) << bad;
    EXPECT_EQ(sol.result.t, 0.0);
    EXPECT_LE(sol.result.n_rhs, 2);
    EXPECT_NE(sol.result.message.find("right-hand side is not finite"), std::string::npos) << sol.result.message;
  }
}

// A state so large that |f| overflows the error norm (v = 1e200 in the plant): the starting
// step estimate must not become NaN or 0 and loop.
TEST(Hardening, Dopri5OverflowingNormEnds) {
  FunctionSystem sys(1, [](double, const StateVector& x, StateVector& dx) { dx[0] = x[0] * x[0]; });
  const auto t0 = std::chrono::steady_clock::now();
  const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({1e200}), 1.0, StepperOptions{});
  EXPECT_LT(seconds_since(t0), 1.0);
  EXPECT_TRUE(sol.result.status == IntegrationStatus::NonFiniteState ||
              sol.result.status == IntegrationStatus::StepSizeTooSmall)
      << sol.result.message;
}

// NaN appearing in the middle of the run (a NaN input after t = 0.3): a non-finite status there.
TEST(Hardening, Dopri5NonFiniteDerivativeLater) {
  FunctionSystem sys(1, [](double t, const StateVector& x, StateVector& dx) { dx[0] = t > 0.3 ? kNaN : -x[0]; });
  const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({1.0}), 1.0, StepperOptions{});
  EXPECT_EQ(sol.result.status, IntegrationStatus::NonFiniteState) << sol.result.message;
  EXPECT_LE(sol.result.t, 0.3 + 1e-12);
  EXPECT_LT(sol.result.n_rhs, 2000);
}

// A discontinuous right-hand side that chatters at x = 0 (x' = -sign(x)): the accepted steps
// collapse to ~ atol and stay there; the run stops as Stalled soon after, not after 5e7 steps.
TEST(Hardening, Dopri5ChatterIsStalled) {
  FunctionSystem sys(1, [](double, const StateVector& x, StateVector& dx) { dx[0] = x[0] > 0.0 ? -1.0 : 1.0; });
  StepperOptions o;
  o.rtol = o.atol = 1e-12;
  const auto t0 = std::chrono::steady_clock::now();
  const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({0.5}), 1.0, o);
  EXPECT_LT(seconds_since(t0), 2.0);
  ASSERT_EQ(sol.result.status, IntegrationStatus::Stalled) << sol.result.message;
  EXPECT_GE(sol.result.t, 0.5 - 1e-6);  // it crawled from the switching point on
  EXPECT_LT(sol.result.t, 0.6);
  EXPECT_GE(sol.result.n_steps, o.stall_steps);
  EXPECT_LT(sol.result.n_steps, o.stall_steps + 1000);
  EXPECT_NE(sol.result.message.find("stalled"), std::string::npos);
  // Off (stall_steps = 0): the old behaviour, here cut by a small max_steps.
  o.stall_steps = 0;
  o.max_steps = 30'000;
  EXPECT_EQ(solve<Dopri5>(sys, 0.0, vec({0.5}), 1.0, o).result.status, IntegrationStatus::MaxStepsExceeded);
}

// Small steps that are legitimate: a fast transient (a pulse of width 1e-8 s at the start of a
// 1 s interval) takes a run of steps below the stall floor, then the steps grow again: no stall.
TEST(Hardening, Dopri5FastTransientIsNoStall) {
  FunctionSystem sys(1, [](double t, const StateVector&, StateVector& dx) { dx[0] = 1e8 * std::exp(-1e8 * t); });
  StepperOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({0.0}), 1.0, o);
  ASSERT_EQ(sol.result.status, IntegrationStatus::Success) << sol.result.message;
  EXPECT_NEAR(sol.x.back()[0], 1.0, 1e-8);  // x(1) = 1 - exp(-1e8)
  long below_floor = 0;
  for (std::size_t i = 1; i < sol.t.size(); ++i) below_floor += sol.t[i] - sol.t[i - 1] < o.stall_step_rel;
  EXPECT_GT(below_floor, 10);  // the detection was exercised, and did not fire
  EXPECT_LT(below_floor, o.stall_steps);
}

// An Interrupt requested from another thread ends a long run within the check interval.
TEST(Hardening, InterruptFromAnotherThread) {
  FunctionSystem sys(1, [](double, const StateVector& x, StateVector& dx) { dx[0] = -x[0]; });
  StepperOptions o;
  o.dt = 1e-7;
  o.max_steps = 1'000'000'000;
  Interrupt interrupt;
  o.interrupt = &interrupt;
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    interrupt.request();
  });
  const auto t0 = std::chrono::steady_clock::now();
  Rk4 stepper;
  const IntegrationResult r = integrate(stepper, sys, 0.0, vec({1.0}), 100.0, o);
  const double elapsed = seconds_since(t0);
  stopper.join();
  EXPECT_EQ(r.status, IntegrationStatus::Interrupted) << r.message;
  EXPECT_LT(elapsed, 0.1 + 0.1);
  EXPECT_GT(r.t, 0.0);
  EXPECT_LT(r.t, 100.0);
}

// The poll function runs on the owning thread at most once per interval and can request it.
TEST(Hardening, InterruptPollFunction) {
  struct Counter {
    int calls = 0;
  } counter;
  Interrupt interrupt([](void* c) { return ++static_cast<Counter*>(c)->calls >= 3; }, &counter,
                      std::chrono::milliseconds(5));
  FunctionSystem sys(1, [](double, const StateVector& x, StateVector& dx) { dx[0] = -x[0]; });
  StepperOptions o;
  o.interrupt = &interrupt;
  o.rtol = o.atol = 1e-12;
  o.h_max = 1e-6;
  o.max_steps = 1'000'000'000;
  o.stall_steps = 0;
  const IntegrationResult r = solve<Dopri5>(sys, 0.0, vec({1.0}), 1e3, o).result;
  EXPECT_EQ(r.status, IntegrationStatus::Interrupted) << r.message;
  EXPECT_EQ(counter.calls, 3);
  // Not the owning thread: the poll function is never called there, only the flag is read.
  Interrupt other([](void*) { return true; }, nullptr, std::chrono::milliseconds(0));
  bool seen = true;
  std::thread([&] { seen = other.check(); }).join();
  EXPECT_FALSE(seen);
  EXPECT_TRUE(other.check());
}

// SciPy's gh-17341 case: no right-hand side (not even the starting-step probe) past t_end.
TEST(Hardening, Dopri5NeverEvaluatesPastTEnd) {
  for (const double t_end : {1e-4, 1e-9, 0.5}) {
    double t_max = -1.0;
    FunctionSystem sys(1, [&t_max](double t, const StateVector& x, StateVector& dx) {
      t_max = std::max(t_max, t);
      dx[0] = 2.0 * x[0];
    });
    const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({1.0}), t_end, StepperOptions{});
    EXPECT_EQ(sol.result.status, IntegrationStatus::Success);
    EXPECT_LE(t_max, t_end) << t_end;
    EXPECT_NEAR(sol.x.back()[0], std::exp(2.0 * t_end), 1e-6 * std::exp(2.0 * t_end));
  }
}

// A terminal event at its n-th occurrence (x'' = -x, x(0) = 1: x = 0 at pi/2 + k pi).
TEST(Hardening, TerminalEventAtItsNthOccurrence) {
  FunctionSystem::Event ev;
  ev.g = [](double, const StateVector& x) { return x[0]; };
  ev.action = EventAction::Stop;
  ev.stop_at = 3;
  ev.record_only = true;
  FunctionSystem sys(
      2,
      [](double, const StateVector& x, StateVector& dx) {
        dx[0] = x[1];
        dx[1] = -x[0];
      },
      {ev});
  StepperOptions o;
  o.event_tol = 1e-15;
  const OdeSolution sol = solve<Dopri5>(sys, 0.0, vec({1.0, 0.0}), 100.0, o);
  EXPECT_EQ(sol.result.status, IntegrationStatus::TerminalEvent);
  ASSERT_EQ(sol.events.size(), 3u);
  EXPECT_NEAR(sol.result.t, 2.5 * M_PI, 1e-6);
  for (const auto& e : sol.events) EXPECT_LT(std::abs(e.x[0]), 1e-13);  // on the event surface
}

// Up-front budgets of the simulator: a DOPRI5 run that cannot finish is refused before it starts.
TEST(Hardening, SimulationBudgetsCheckedUpFront) {
  SimulationOptions o;
  o.integrator = IntegratorKind::Dopri5;
  o.t_end = 1e300;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.t_end = 10.0;
  o.max_step = 1e-9;  // 1e10 steps > max_steps
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.max_step = 1e-6;  // 1e7 steps: within max_steps, but 1e7 log rows > max_log_rows = 1e6
  o.max_log_rows = 1'000'000;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.t_eval = {0.0, 10.0};  // no per-step log: allowed
  EXPECT_NO_THROW(o.validate());
  o.integrator = IntegratorKind::Rk4;
  o.t_eval.clear();
  o.t_end = 1e300;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  // A control period makes both integrators stop at every sample: 1e301 samples are refused,
  // 1e4 (t_end 10 s, period 1 ms) are not.
  for (const IntegratorKind kind : {IntegratorKind::Rk4, IntegratorKind::Dopri5}) {
    SimulationOptions p;
    p.integrator = kind;
    p.control_period = 1e-300;
    try {
      p.validate();
      ADD_FAILURE() << "a control period of 1e-300 s was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("control_period"), std::string::npos) << e.what();
    }
    p.control_period = 1e-3;
    EXPECT_NO_THROW(p.validate());
  }
}

// Thread counts are capped at the core count.
TEST(Hardening, ThreadCountCapped) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(batch_thread_count(1500, 1500), cores);
  EXPECT_EQ(batch_thread_count(99999999, 10), std::min(10, cores));
}

// An exception escaping a lanes group (here thrown by `done`, as a std::bad_alloc would be):
// the group's runs in flight are handed to `failed` first, then it propagates -- never terminate.
TEST(Hardening, LanesGroupExceptionBecomesFailedRuns) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.options.t_end = 0.5;
  const LanesKernel kernel(c, {}, 0.2 * kDegree);
  std::atomic<long> counter{0};
  const long n = 40;
  std::vector<int> state(n, 0);  // 1 done, 2 failed
  auto next = [&]() -> long {
    const long i = counter++;
    return i < n ? i : -1;
  };
  auto build = [&](long, ScenarioConfig& cfg) { cfg.validate(); };
  auto done = [&](long i, const LaneRunResult&) {
    if (i == 5) throw std::bad_alloc();
    state[i] = 1;
  };
  auto failed = [&](long i, const std::exception&) { state[i] = 2; };
  EXPECT_THROW(kernel.run(next, build, done, failed), std::bad_alloc);
  int n_failed = 0;
  for (int s : state) n_failed += s == 2;
  EXPECT_GE(n_failed, 1);  // the runs in flight in the group when it threw
}

// A batch interrupted from another thread returns promptly, flagged, with the unfinished rows
// marked Interrupted (both engines).
TEST(Hardening, BatchInterrupted) {
  ScenarioConfig c = scenarios::paper_fig3();
  c.options.t_end = 10.0;
  const long n = 4000;
  RowMatrix values(n, 1);
  const double v0 = get_parameter(c, "x0.v");
  for (long i = 0; i < n; ++i) values(i, 0) = v0 * (1.0 + 1e-4 * static_cast<double>(i % 7));
  for (const char* engine : {"scalar", "lanes"}) {
    Interrupt interrupt;
    BatchOptions o;
    o.num_threads = 2;
    o.engine = engine;
    o.interrupt = &interrupt;
    std::thread stopper([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      interrupt.request();
    });
    const auto t0 = std::chrono::steady_clock::now();
    const BatchResult r = run_batch(c, {"x0.v"}, values, o);
    const double elapsed = seconds_since(t0);
    stopper.join();
    EXPECT_TRUE(r.interrupted) << engine;
    EXPECT_LT(elapsed, 0.2 + 0.3) << engine;
    long n_interrupted = 0;
    for (int s : r.status) n_interrupted += s == static_cast<int>(IntegrationStatus::Interrupted);
    EXPECT_GT(n_interrupted, 0) << engine;
  }
}
