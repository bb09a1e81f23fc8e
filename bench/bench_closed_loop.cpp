// hsuv's closed-loop RK4 step (plant + adaptive backstepping SMC + reference model + logging)
// against a minimal hand-written loop of the same equations.
//
//   cmake -S . -B build -DHSUV_BUILD_BENCHMARKS=ON && cmake --build build -j && ./build/hsuv_bench --benchmark_filter=ClosedLoop
//
// Both sides run paper-fig2 (torpedo_533, density `paper`, wetted-length exit, ABSMC with the
// 5-vector regressor and the paper's gains, controller model `water`, theta_c = 5 deg sin(0.2 pi t),
// RK4 dt = 1 ms, 10 s, elevator held over each step, one log row of 23 columns per step into a
// fresh array per run). The baseline is what a careful person writes by hand: one sqrt, one atan2,
// one sincos per stage, the law's evaluation at the step start reused by the first stage, theta_c
// computed once per distinct stage time, the surface regime switched by a sign check of the
// three surface heights at the step ends (one cos per step; no event location and no re-step:
// that is the minimum, hsuv locates each kink to 1e-12 s). Reports only, asserts nothing.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "hsuv/scenario.hpp"

using namespace hsuv;

namespace {

ScenarioConfig fig2() {
  ScenarioConfig c = scenarios::paper_fig2();
  c.options.integrator = IntegratorKind::Rk4;
  c.options.dt = 1e-3;
  c.options.t_end = 10.0;
  c.options.control_hold = ControlHold::Step;
  return c;
}

/// The hand-written loop: the same equations (docs/model.md, docs/controllers.md), plain doubles.
struct Baseline {
  // plant = controller model here (fig2 has no perturbation)
  double m, L, S, Jz, xc, yc, l11, l22, l26, l66, Cx, Cya, Cyd, Cyw, mza, mzd, mzw, T0, dmax;
  double rho, G, Bw, xs;
  double k1, k2, A, w_cmd;
  double c, k, qs, delta, gamma, phimax, scale[5];
  // water-model constants of the law (sigma = 1)
  double a_w, b_w, c_w, D_w, m11_w;

  explicit Baseline(const ScenarioConfig& cf) {
    const VehicleParams& p = cf.plant_vehicle;
    m = p.m, L = p.L, S = p.S, Jz = p.Jz, xc = p.xc, yc = p.yc, l11 = p.lambda11, l22 = p.lambda22;
    l26 = p.lambda26, l66 = p.lambda66, Cx = p.Cx, Cya = p.Cy_alpha, Cyd = p.Cy_delta, Cyw = p.Cy_omega;
    mza = p.mz_alpha, mzd = p.mz_delta, mzw = p.mz_omega, T0 = p.thrust.T0, dmax = p.delta_max;
    rho = cf.environment.rho_water, G = m * cf.environment.g, Bw = rho * cf.environment.g * p.V;
    xs = cf.environment.x_s;
    k1 = cf.reference.k1, k2 = cf.reference.k2, A = cf.command.amplitude, w_cmd = 2.0 * kPi * cf.command.frequency;
    const AdaptiveSettings& st = cf.controller.adaptive;
    c = st.gains.c, k = st.gains.k, qs = st.gains.q_s, delta = st.gains.delta, gamma = st.gamma, phimax = st.phi_max;
    for (int j = 0; j < 5; ++j) scale[j] = st.scale[j];
    m11_w = m + l11, a_w = m + l22, b_w = m * xc + l26, c_w = Jz + l66, D_w = a_w * c_w - b_w * b_w;
  }

  static constexpr int N = 13;  // vx vy w th x0 y0 z1r z2r ph0..4
  struct Eval {
    double v, alpha, st, ct, thc, u_cmd, s, V;
    double dph[5];
  };

  double cmd_t = -1.0, cmd_v = 0.0;
  double command(double t) {
    if (t != cmd_t) cmd_t = t, cmd_v = A * std::sin(w_cmd * t);
    return cmd_v;
  }

  /// Law at (t, X): kinematics, command, reference-model acceleration, delta_cmd, phihat rates.
  void law(double t, const double* X, Eval& e) {
    const double vx = X[0], vy = X[1], w = X[2], th = X[3];
    e.v = std::sqrt(vx * vx + vy * vy);
    e.alpha = -std::atan2(vy, vx);
    e.st = std::sin(th), e.ct = std::cos(th);
    e.thc = command(t);
    const double z2r_dot = -k1 * X[6] - k2 * X[7] + k1 * e.thc;
    const double e1 = th - X[6], e2 = w - X[7], s = c * e1 + e2;
    const double q = 0.5 * rho * e.v * e.v, qv = 0.5 * rho * e.v;
    const double dG = G - Bw;
    const double Y0 = q * S * Cya * e.alpha + qv * S * L * Cyw * w + dG * e.st - m * vx * w;
    const double M0 = q * S * L * mza * e.alpha + qv * S * L * L * mzw * w + G * (yc * e.ct + xc * e.st) - m * xc * vx * w;
    const double f3 = (a_w * M0 - b_w * Y0) / D_w;
    const double g3 = (a_w * q * S * L * mzd - b_w * q * S * Cyd) / D_w;
    const double d[5] = {vx * w, -e.v * e.v * e.alpha, -e.v * w, e.st, e.ct};
    double dbar[5], phi_term = 0.0, tilde = 0.0;
    for (int j = 0; j < 5; ++j) dbar[j] = d[j] / scale[j], phi_term += X[8 + j] * dbar[j], tilde += X[8 + j] * X[8 + j];
    const double num = z2r_dot - f3 - c * e2 - e1 - phi_term - k * s - qs * s / (std::abs(s) + delta);
    e.u_cmd = std::clamp(num / g3, -1000.0 * dmax, 1000.0 * dmax);
    e.s = s;
    e.V = 0.5 * (e1 * e1 + s * s) + 0.5 * tilde / gamma;
    const double mu = std::clamp((1.1 * dmax - std::abs(e.u_cmd)) / (0.1 * dmax), 0.0, 1.0);
    for (int j = 0; j < 5; ++j) {
      double r = mu * gamma * dbar[j] * s;
      if ((X[8 + j] >= phimax && r > 0.0) || (X[8 + j] <= -phimax && r < 0.0)) r = 0.0;
      e.dph[j] = r;
    }
  }

  /// Closed-loop derivative with the held elevator u, in regime 0/1/2 (submerged/crossing/air).
  void rhs(double t, const double* X, double u, int regime, const Eval& e, double* dX) {
    const double vx = X[0], vy = X[1], w = X[2];
    double sigma = regime == 0 ? 1.0 : 0.0, s_b = 0.0, sdot = 0.0;
    if (regime == 1) {
      sigma = 0.5 + (xs - X[4]) / (L * std::abs(e.ct));
      s_b = (e.ct > 0.0 ? 1.0 : -1.0) * (sigma - 1.0) * L / 2.0;
      (void)sdot;  // kappa = 0: no shed-momentum term
    }
    const double m11 = m + sigma * l11, a = m + sigma * l22, b = m * xc + sigma * l26, cc = Jz + sigma * l66;
    const double B = sigma * Bw, dG = G - B;
    const double q = 0.5 * rho * e.v * e.v, qv = 0.5 * rho * e.v;
    const double Fx = T0 - q * S * Cx - dG * e.ct + m * (vy * w + xc * w * w);
    const double Fy = q * S * (Cya * e.alpha + Cyd * u) + qv * S * L * Cyw * w + dG * e.st - m * vx * w;
    const double Mz = q * S * L * (mza * e.alpha + mzd * u) + qv * S * L * L * mzw * w + G * (yc * e.ct + xc * e.st) -
                      s_b * B * e.st - m * xc * vx * w;
    const double D = a * cc - b * b;
    dX[0] = Fx / m11;
    dX[1] = (cc * Fy - b * Mz) / D;
    dX[2] = (a * Mz - b * Fy) / D;
    dX[3] = w;
    dX[4] = vx * e.ct - vy * e.st;
    dX[5] = vx * e.st + vy * e.ct;
    dX[6] = X[7];
    dX[7] = -k1 * X[6] - k2 * X[7] + k1 * e.thc;
    for (int j = 0; j < 5; ++j) dX[8 + j] = e.dph[j];
  }

  int regime_of(const double* X, double ct) const {
    const double half = 0.5 * L * std::abs(ct), h = X[4] - xs;
    return h + half < 0.0 ? 0 : (h - half < 0.0 ? 1 : 2);
  }

  /// One run; returns the log (rows x 23, row-major).
  std::vector<double> run(const double* x_public, double dt, double t_end) {
    constexpr int cols = 23;
    const long n_steps = static_cast<long>(std::llround(t_end / dt));
    std::vector<double> log(static_cast<std::size_t>(n_steps + 1) * cols);
    double X[N] = {x_public[0] * std::cos(x_public[1]), -x_public[0] * std::sin(x_public[1]), x_public[2], x_public[3],
                   x_public[4], x_public[5], x_public[3], x_public[2], 0, 0, 0, 0, 0};
    int regime = regime_of(X, std::cos(X[3]));
    double k1v[N], k2v[N], k3v[N], k4v[N], Y[N];
    Eval e0, e;
    cmd_t = -1.0;
    for (long i = 0; i <= n_steps; ++i) {
      const double t = i * dt;
      law(t, X, e0);  // the sample (held over the step), the log row and the first stage
      const double u = std::clamp(e0.u_cmd, -dmax, dmax);
      double* r = log.data() + i * cols;
      r[0] = t, r[1] = e0.v, r[2] = e0.alpha, r[3] = X[2], r[4] = X[3], r[5] = X[4], r[6] = X[5], r[7] = e0.thc;
      r[8] = X[6], r[9] = X[7], r[10] = X[3] - X[6], r[11] = X[2] - X[7], r[12] = e0.s, r[13] = u, r[14] = e0.u_cmd;
      r[15] = regime == 0 ? 1.0 : (regime == 2 ? 0.0 : std::clamp(0.5 + (xs - X[4]) / (L * std::abs(e0.ct)), 0.0, 1.0));
      r[16] = regime, r[17] = e0.V;
      for (int j = 0; j < 5; ++j) r[18 + j] = X[8 + j];
      if (i == n_steps) break;
      rhs(t, X, u, regime, e0, k1v);
      for (int j = 0; j < N; ++j) Y[j] = X[j] + 0.5 * dt * k1v[j];
      law(t + 0.5 * dt, Y, e), rhs(t + 0.5 * dt, Y, u, regime, e, k2v);
      for (int j = 0; j < N; ++j) Y[j] = X[j] + 0.5 * dt * k2v[j];
      law(t + 0.5 * dt, Y, e), rhs(t + 0.5 * dt, Y, u, regime, e, k3v);
      for (int j = 0; j < N; ++j) Y[j] = X[j] + dt * k3v[j];
      law(t + dt, Y, e), rhs(t + dt, Y, u, regime, e, k4v);
      for (int j = 0; j < N; ++j) X[j] += dt / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
      regime = regime_of(X, std::cos(X[3]));  // sign check of the surface heights at the step end
    }
    return log;
  }
};

}  // namespace

/// The baseline: ns per RK4 step = time / 10,000.
static void BM_ClosedLoopBaseline(benchmark::State& state) {
  const ScenarioConfig cf = fig2();
  Baseline b(cf);
  for (auto _ : state) {
    std::vector<double> log = b.run(cf.x0.data(), cf.options.dt, cf.options.t_end);
    benchmark::DoNotOptimize(log.data());
  }
  state.counters["ns_per_step"] = benchmark::Counter(1e4, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ClosedLoopBaseline)->Unit(benchmark::kMillisecond);

/// hsuv: Simulator::run of the same scenario (events located, log of 23 columns per step).
static void BM_ClosedLoopHsuv(benchmark::State& state) {
  const ScenarioConfig cf = fig2();
  const Simulator sim = make_simulator(cf);
  long steps = 0;
  for (auto _ : state) {
    const SimulationResult r = sim.run(cf.x0);
    steps = r.n_steps;
    benchmark::DoNotOptimize(r.log.data());
  }
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["ns_per_step"] = benchmark::Counter(1e4, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ClosedLoopHsuv)->Unit(benchmark::kMillisecond);

#if defined(__GLIBC__)
// A warm allocator for every benchmark of the binary, as in a long-running process: freed logs
// (~1.8 MB per run) stay in the heap. Otherwise alternating two such blocks (the paired benchmark)
// makes glibc trim them and every run pays ~0.5 ms of page faults, hiding the loops' cost.
static const bool kWarmAllocator = [] {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  return true;
}();
#endif

/// Target 1 as one number: baseline and hsuv alternate within each iteration (a slow moment of a
/// shared machine hits both), counters in ns per step and their ratio (hsuv / baseline).
static void BM_ClosedLoopPaired(benchmark::State& state) {
  using clock = std::chrono::steady_clock;
  const ScenarioConfig cf = fig2();
  Baseline b(cf);
  const Simulator sim = make_simulator(cf);
  double t_base = 0.0, t_hsuv = 0.0;
  for (auto _ : state) {
    const auto t0 = clock::now();
    std::vector<double> log = b.run(cf.x0.data(), cf.options.dt, cf.options.t_end);
    benchmark::DoNotOptimize(log.data());
    const auto t1 = clock::now();
    const SimulationResult r = sim.run(cf.x0);
    benchmark::DoNotOptimize(r.log.data());
    const auto t2 = clock::now();
    t_base += std::chrono::duration<double, std::nano>(t1 - t0).count();
    t_hsuv += std::chrono::duration<double, std::nano>(t2 - t1).count();
  }
  const double steps = 1e4 * static_cast<double>(state.iterations());
  state.counters["baseline_ns_per_step"] = t_base / steps;
  state.counters["hsuv_ns_per_step"] = t_hsuv / steps;
  state.counters["ratio"] = t_hsuv / t_base;
}
BENCHMARK(BM_ClosedLoopPaired)->Unit(benchmark::kMillisecond);

/// The run of BM_ClosedLoopHsuv through the step API: reset, then 1,000 steps of 10 ms (10 RK4
/// steps each), as a policy or a learning environment drives it; the difference to
/// BM_ClosedLoopHsuv is the cost of pausing and resuming (and of reset's configuration copy).
static void BM_ClosedLoopStepped(benchmark::State& state) {
  const ScenarioConfig cf = fig2();
  Simulator sim = make_simulator(cf);
  for (auto _ : state) {
    sim.reset(cf.x0);
    while (!sim.step(0.01).done) {
    }
    benchmark::DoNotOptimize(sim.log().data());
  }
  state.counters["steps"] = static_cast<double>(sim.result().n_steps);
  state.counters["ns_per_step"] = benchmark::Counter(1e4, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ClosedLoopStepped)->Unit(benchmark::kMillisecond);

/// fig3 (the perturbed plant) through hsuv: the scalar single-run loop that the lane-batched
/// benchmark (bench_lanes.cpp) compares against.
static void BM_ClosedLoopHsuvFig3(benchmark::State& state) {
  ScenarioConfig cf = fig2();
  cf.perturbation.delta_f3 = 3.5;
  cf.perturbation.delta_g3 = 3.5;
  const Simulator sim = make_simulator(cf);
  for (auto _ : state) benchmark::DoNotOptimize(sim.run(cf.x0).log.data());
  state.counters["ns_per_step"] = benchmark::Counter(1e4, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ClosedLoopHsuvFig3)->Unit(benchmark::kMillisecond);
