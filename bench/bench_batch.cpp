// Batch throughput (the robustness issue, item 8): runs of paper-fig3 per second on 1..N threads.
// Reports only (docs/montecarlo.md); the Python comparison is bench/bench_batch.py.
//   cmake -S . -B build -DHSUV_BUILD_BENCHMARKS=ON && cmake --build build -j && ./build/hsuv_bench --benchmark_filter=Batch
#include <benchmark/benchmark.h>

#include <random>

#include "hsuv/batch.hpp"

using namespace hsuv;

namespace {

void BM_BatchFig3(benchmark::State& state) {
  const ScenarioConfig c = scenarios::paper_fig3();
  const std::vector<std::string> names = {"plant.Cy_alpha", "plant.mz_alpha", "plant.lambda22", "plant.lambda66"};
  const int n = 32;
  RowMatrix v(n, static_cast<Eigen::Index>(names.size()));
  std::mt19937_64 gen(1);
  std::uniform_real_distribution<double> u(0.8, 1.2);
  for (int i = 0; i < n; ++i)
    for (std::size_t j = 0; j < names.size(); ++j) v(i, static_cast<Eigen::Index>(j)) = get_parameter(c, names[j]) * u(gen);
  BatchOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(run_batch(c, names, v, o));
  state.SetItemsProcessed(state.iterations() * n);  // items/s = runs/s
}
BENCHMARK(BM_BatchFig3)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
