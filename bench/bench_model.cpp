// Microbenchmarks of the plant and of whole runs (issue: foundation, item 9). Reports only.
//   cmake -S . -B build -DHSUV_BUILD_BENCHMARKS=ON && cmake --build build -j && ./build/hsuv_bench
#include <benchmark/benchmark.h>

#include <memory>

#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"
#include "hsuv/simulator.hpp"

using namespace hsuv;

namespace {

Vector6 crossing_state() {
  Vector6 xb;
  xb << 33.0, -0.5, 0.05, 0.05, 0.5, 0.0;  // inside the crossing: every term active
  return xb;
}

Simulator paper_fig2(IntegratorKind integrator, bool continuous = false) {
  ModelOptions mo;
  mo.density = DensityMode::Paper;
  const Model plant(presets::torpedo_533(), Environment{}, mo);
  auto ctrl = std::make_shared<AdaptiveBacksteppingSMC>(plant, AdaptiveSettings{}, ControllerModel::Water);
  SimulationOptions so;
  so.integrator = integrator;
  so.t_end = 10.0;
  so.control_hold = continuous ? ControlHold::Continuous : ControlHold::Step;
  return Simulator(plant, ctrl, ReferenceModel{}, Command::sine(5.0 * kDegree, 0.1), Perturbation{}, so);
}

}  // namespace

static void BM_PlantRhs(benchmark::State& state) {
  const Model model;
  const Vector6 xb = crossing_state();
  Vector6 d;
  PlantInput in;
  in.delta_e = 0.01;
  for (auto _ : state) {
    model.body_derivatives(1.0, xb.data(), in, Regime::Crossing, d.data());
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PlantRhs);

static void BM_PitchChannel(benchmark::State& state) {
  const Model model;
  const Vector6 xb = crossing_state();
  const Kinematics k = Kinematics::of_body(xb.data());
  const Immersion im = model.immersion(xb[4], xb[3]);
  for (auto _ : state) benchmark::DoNotOptimize(model.pitch_channel(1.0, k, im));
}
BENCHMARK(BM_PitchChannel);

/// One RK4 step of the open-loop plant (4 right-hand sides), through the library's stepper.
static void BM_PlantRk4Step(benchmark::State& state) {
  struct PlantSystem : SystemBase {
    Model model;
    int dim() const { return 6; }
    void rhs(double t, const StateVector& x, StateVector& dx) {
      PlantInput in;
      in.delta_e = 0.01;
      model.body_derivatives(t, x.data(), in, Regime::Submerged, dx.data());
    }
  } sys;
  StepperOptions so;
  so.dt = 1e-3;
  Rk4 rk4;
  StateVector x0 = crossing_state();
  x0[4] = -100.0;
  rk4.reset(sys, 0.0, x0, so);
  double t = 0.0;
  for (auto _ : state) {
    t += 1e-3;
    benchmark::DoNotOptimize(rk4.step(sys, t));
  }
}
BENCHMARK(BM_PlantRk4Step);

/// paper-fig2, 10 s, RK4 dt = 1 ms (10,000 steps, log every step): per step = time / 10,000.
static void BM_PaperFig2Rk4Run(benchmark::State& state) {
  const Simulator sim = paper_fig2(IntegratorKind::Rk4);
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -150.0, 0.0;
  for (auto _ : state) benchmark::DoNotOptimize(sim.run(x0).log.data());
  state.counters["steps"] = 10000;
}
BENCHMARK(BM_PaperFig2Rk4Run)->Unit(benchmark::kMillisecond);

/// paper-fig2, 10 s, DOPRI5 rtol 1e-8, continuous control (a smooth closed loop).
static void BM_PaperFig2Dopri5Run(benchmark::State& state) {
  const Simulator sim = paper_fig2(IntegratorKind::Dopri5, true);
  Vector6 x0;
  x0 << 20.0, 0.0, 0.0, 0.0, -150.0, 0.0;
  long steps = 0;
  for (auto _ : state) {
    const SimulationResult r = sim.run(x0);
    steps = r.n_steps;
    benchmark::DoNotOptimize(r.log.data());
  }
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_PaperFig2Dopri5Run)->Unit(benchmark::kMillisecond);
