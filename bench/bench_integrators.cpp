// Microbenchmarks of one RK4 / DOPRI5 step on a toy system (a chain of 6 coupled damped
// oscillators, 12 states: the size class of the hsuv plant).
#include "hsuv/integrators.hpp"

#include <benchmark/benchmark.h>

namespace {

using hsuv::StateVector;

struct OscillatorChain : hsuv::SystemBase {
  static constexpr int kMasses = 6;
  int dim() const { return 2 * kMasses; }
  void rhs(double, const StateVector& x, StateVector& d) {
    for (int i = 0; i < kMasses; ++i) {
      const double left = i > 0 ? x[i - 1] : 0.0, right = i + 1 < kMasses ? x[i + 1] : 0.0;
      d[i] = x[kMasses + i];
      d[kMasses + i] = -2.0 * x[i] + left + right - 0.1 * x[kMasses + i];
    }
  }
};

template <class Stepper>
void BM_Step(benchmark::State& state) {
  OscillatorChain sys;
  StateVector x0 = StateVector::Zero(sys.dim());
  x0[0] = 1.0;
  hsuv::StepperOptions opts;
  opts.dt = 1e-3;
  opts.h_init = 1e-3;
  opts.h_max = 1e-3;  // the same step size for both steppers
  Stepper stepper;
  stepper.reset(sys, 0.0, x0, opts);
  for (auto _ : state) {
    stepper.step(sys, std::numeric_limits<double>::infinity());
    benchmark::DoNotOptimize(stepper.x().data());
  }
  state.counters["rhs/step"] =
      static_cast<double>(stepper.n_rhs()) / static_cast<double>(stepper.n_steps());
}

BENCHMARK_TEMPLATE(BM_Step, hsuv::Rk4);
BENCHMARK_TEMPLATE(BM_Step, hsuv::Dopri5);

}  // namespace
