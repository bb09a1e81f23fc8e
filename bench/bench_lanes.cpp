// The lanes kernel (vectorised across runs) against the scalar batch.
// 1000 paper-fig3 runs with +/-20 % on four hydrodynamic parameters, engine scalar vs lanes, on 1
// and 2 threads: runs/s (items/s) and ns per right-hand-side evaluation per core (counter
// ns_per_eval: wall time x threads / (runs x 4 evaluations x 10,000 RK4 steps); the scalar path
// also pays its event re-steps, the kernel its one-lane surface steps).
// The same runs with DOPRI5 at rtol 1e-8 (atol 1e-11), engine scalar vs lanes (adaptive lanes:
// each lane its own step size), and with DOP853 at rtol 1e-10 (atol 1e-12), one thread: runs/s
// of process CPU time (items/s).
//   ./build/hsuv_bench --benchmark_filter=Lanes            (HSUV_LANES_RUNS=n changes the 1000)
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <random>

#include "hsuv/batch.hpp"

using namespace hsuv;

namespace {

int n_runs() {
  const char* e = std::getenv("HSUV_LANES_RUNS");
  return e != nullptr ? std::max(1, std::atoi(e)) : 1000;
}

/// RK4 (the scenario's 1 ms) unless an adaptive integrator and its tolerances are given.
void run(benchmark::State& state, const char* engine, IntegratorKind integrator = IntegratorKind::Rk4,
         double rtol = 0.0, double atol = 0.0) {
  ScenarioConfig c = scenarios::paper_fig3();
  if (integrator != IntegratorKind::Rk4) {
    c.options.integrator = integrator;
    c.options.rtol = rtol;
    c.options.atol = atol;
  }
  const std::vector<std::string> names = {"plant.Cy_alpha", "plant.mz_alpha", "plant.lambda22", "plant.lambda66"};
  const int n = n_runs();
  RowMatrix v(n, static_cast<Eigen::Index>(names.size()));
  std::mt19937_64 gen(1);
  std::uniform_real_distribution<double> u(0.8, 1.2);
  for (int i = 0; i < n; ++i)
    for (std::size_t j = 0; j < names.size(); ++j) v(i, static_cast<Eigen::Index>(j)) = get_parameter(c, names[j]) * u(gen);
  BatchOptions o;
  o.engine = engine;
  o.num_threads = static_cast<int>(state.range(0));
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) benchmark::DoNotOptimize(run_batch(c, names, v, o));
  const double wall_ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  state.SetItemsProcessed(state.iterations() * n);  // items/s = runs/s
  const double evals = 4.0 * (c.options.t_end / c.options.dt) * n * static_cast<double>(state.iterations());
  // a plain number in ns (a kIsRate | kInvert counter printed the value with an "s" unit)
  state.counters["ns_per_eval"] = benchmark::Counter(wall_ns * o.num_threads / evals);
}

void BM_LanesFig3Scalar(benchmark::State& state) { run(state, "scalar"); }
void BM_LanesFig3Lanes(benchmark::State& state) { run(state, "lanes"); }
BENCHMARK(BM_LanesFig3Scalar)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_LanesFig3Lanes)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
void BM_LanesFig3Dopri5Scalar(benchmark::State& state) { run(state, "scalar", IntegratorKind::Dopri5, 1e-8, 1e-11); }
void BM_LanesFig3Dopri5Lanes(benchmark::State& state) { run(state, "lanes", IntegratorKind::Dopri5, 1e-8, 1e-11); }
BENCHMARK(BM_LanesFig3Dopri5Scalar)->Arg(1)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->Iterations(1);
BENCHMARK(BM_LanesFig3Dopri5Lanes)->Arg(1)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->Iterations(1);
void BM_LanesFig3Dop853Scalar(benchmark::State& state) { run(state, "scalar", IntegratorKind::Dop853, 1e-10, 1e-12); }
void BM_LanesFig3Dop853Lanes(benchmark::State& state) { run(state, "lanes", IntegratorKind::Dop853, 1e-10, 1e-12); }
BENCHMARK(BM_LanesFig3Dop853Scalar)->Arg(1)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->Iterations(1);
BENCHMARK(BM_LanesFig3Dop853Lanes)->Arg(1)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->Iterations(1);

}  // namespace
