// The lanes kernel against a hand-written SIMD-across-runs loop of the same equations, in one
// benchmark: the batch of bench_lanes.cpp (1000 paper-fig3 runs, +/-20 % on Cy_alpha, mz_alpha,
// lambda22 and lambda66 of the plant, RK4 1 ms, 10 s), one thread, the three alternating in
// each iteration:
//   * lanes:    run_batch with the lanes kernel (every row the scalar path's bit for bit, the
//               metrics of every run, events at the surface, the checks of every step);
//   * hand:     4 runs per AVX2 vector in lock step, glibc's vector sin, cos and atan2 (libmvec),
//               fused multiply-adds, the crossing switched by a sign check at the step ends (no
//               event location, no re-step), only rms and max of e1 kept;
//   * hand_hsuv: the same loop with hsuv's math functions and no fused multiply-add: the
//               operations of the one-source design, without its driver, events and metrics.
// Counters: ns per right-hand-side evaluation per core of each (time / (runs x 4 x 10,000)), the
// ratios lanes / hand and lanes / hand_hsuv (medians over the iterations), and the largest
// relative difference of a run's rms and max of e1 between each hand loop and the kernel (that
// they run the same equations: max e1 agrees to rounding, rms e1 to a few 1e-6, which the
// crossing's sign check instead of located events moves). Reports only, asserts nothing.
// Needs AVX2 and FMA (skipped otherwise).
//   ./build/hsuv_bench --benchmark_filter=LanesHand      (HSUV_LANES_RUNS=n changes the 1000)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include "hsuv/batch.hpp"
#include "hsuv/scalar.hpp"

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define HSUV_HAND_LOOP 1
#include <immintrin.h>
#pragma GCC diagnostic ignored "-Wpsabi"  // every vector function below is inlined into one target
extern "C" {
__m256d _ZGVdN4v_sin(__m256d);  // glibc's libmvec, AVX2 variants
__m256d _ZGVdN4v_cos(__m256d);
__m256d _ZGVdN4vv_atan2(__m256d, __m256d);
}
#endif

using namespace hsuv;

namespace {

int n_runs() {
  const char* e = std::getenv("HSUV_LANES_RUNS");
  return e != nullptr ? std::max(1, std::atoi(e)) : 1000;
}

const std::vector<std::string> kNames = {"plant.Cy_alpha", "plant.mz_alpha", "plant.lambda22", "plant.lambda66"};

ScenarioConfig fig3() { return scenarios::paper_fig3(); }

RowMatrix sampled_values(const ScenarioConfig& c, int n) {
  RowMatrix v(n, static_cast<Eigen::Index>(kNames.size()));
  std::mt19937_64 gen(1);
  std::uniform_real_distribution<double> u(0.8, 1.2);
  for (int i = 0; i < n; ++i)
    for (std::size_t j = 0; j < kNames.size(); ++j)
      v(i, static_cast<Eigen::Index>(j)) = get_parameter(c, kNames[j]) * u(gen);
  return v;
}

#ifdef HSUV_HAND_LOOP
using V = Batch<4>;
#define HAND_INLINE inline __attribute__((always_inline))

struct GlibcVectorMath {
  HAND_INLINE static void sincos(V x, V& s, V& c) {
    s = V::raw(reinterpret_cast<V::raw_type>(_ZGVdN4v_sin(reinterpret_cast<__m256d>(x.v))));
    c = V::raw(reinterpret_cast<V::raw_type>(_ZGVdN4v_cos(reinterpret_cast<__m256d>(x.v))));
  }
  HAND_INLINE static V atan2(V y, V x) {
    return V::raw(reinterpret_cast<V::raw_type>(
        _ZGVdN4vv_atan2(reinterpret_cast<__m256d>(y.v), reinterpret_cast<__m256d>(x.v))));
  }
};
struct HsuvMath {
  HAND_INLINE static void sincos(V x, V& s, V& c) { math::sincos(x, s, c); }
  HAND_INLINE static V atan2(V y, V x) { return math::atan2(y, x); }
};

/// The runs' constants: the controller's model and the law (shared), the plant (per run where the
/// batch varies it). docs/model.md and docs/controllers.md give the equations.
struct Constants {
  // plant, shared part (the nominal vehicle: the batch varies the four below)
  double m, L, S, Jz, xc, yc, l11, l26, Cx, Cyd, Cyw, mzd, mzw, T0, dmax, rho, G, Bw, xs, pert_f3, pert_g3;
  // controller's model (water) and law
  double Cya_c, mza_c, a_w, b_w, D_w;
  double k1, k2, A, w_cmd, c, k, qs, delta, gamma, phimax, scale[5];
  // initial state [vx vy w th x0 y0 z1r z2r ph0..4]
  double x0[13];

  explicit Constants(const ScenarioConfig& cf) {
    const VehicleParams& p = cf.plant_vehicle;
    const VehicleParams& n = cf.vehicle;
    m = p.m, L = p.L, S = p.S, Jz = p.Jz, xc = p.xc, yc = p.yc, l11 = p.lambda11, l26 = p.lambda26;
    Cx = p.Cx, Cyd = p.Cy_delta, Cyw = p.Cy_omega, mzd = p.mz_delta, mzw = p.mz_omega, T0 = p.thrust.T0;
    dmax = p.delta_max;
    rho = cf.environment.rho_water, G = m * cf.environment.g, Bw = rho * cf.environment.g * p.V;
    xs = cf.environment.x_s;
    pert_f3 = cf.perturbation.delta_f3, pert_g3 = cf.perturbation.delta_g3;  // paper density: r = 1
    Cya_c = n.Cy_alpha, mza_c = n.mz_alpha;
    a_w = n.m + n.lambda22, b_w = n.m * n.xc + n.lambda26;
    D_w = a_w * (n.Jz + n.lambda66) - b_w * b_w;
    k1 = cf.reference.k1, k2 = cf.reference.k2, A = cf.command.amplitude;
    w_cmd = 2.0 * kPi * cf.command.frequency;
    const AdaptiveSettings& st = cf.controller.adaptive;
    c = st.gains.c, k = st.gains.k, qs = st.gains.q_s, delta = st.gains.delta, gamma = st.gamma;
    phimax = st.phi_max;
    for (int j = 0; j < 5; ++j) scale[j] = st.scale[j];
    const auto& x = cf.x0;
    const double init[13] = {x[0] * std::cos(x[1]), -x[0] * std::sin(x[1]), x[2], x[3], x[4], x[5], x[3], x[2],
                             0, 0, 0, 0, 0};
    std::copy(init, init + 13, x0);
  }
};

/// The plant's varied coefficients of 4 runs.
struct LaneParams {
  V Cya, mza, l22, l66;
};

struct Stage {
  V v, alpha, st, ct, u_cmd;
  V dph[5];
};

/// Kinematics, command, reference model and the adaptive law at (t, X) (theta_c given: the
/// lanes run in lock step, so one scalar sine serves the 4).
template <class Math>
HAND_INLINE void law(const Constants& K, double thc, const V* X, Stage& e) {
  const V vx = X[0], vy = X[1], w = X[2], th = X[3];
  e.v = math::sqrt(vx * vx + vy * vy);
  e.alpha = -Math::atan2(vy, vx);
  Math::sincos(th, e.st, e.ct);
  const V z2r_dot = -K.k1 * X[6] - K.k2 * X[7] + K.k1 * thc;
  const V e1 = th - X[6], e2 = w - X[7], s = K.c * e1 + e2;
  const V q = 0.5 * K.rho * e.v * e.v, qv = 0.5 * K.rho * e.v;
  const double dG = K.G - K.Bw;
  const V Y0 = q * (K.S * K.Cya_c) * e.alpha + qv * (K.S * K.L * K.Cyw) * w + dG * e.st - K.m * vx * w;
  const V M0 = q * (K.S * K.L * K.mza_c) * e.alpha + qv * (K.S * K.L * K.L * K.mzw) * w +
               K.G * (K.yc * e.ct + K.xc * e.st) - (K.m * K.xc) * vx * w;
  const V f3 = (K.a_w * M0 - K.b_w * Y0) / K.D_w;
  const V g3 = q * ((K.a_w * K.S * K.L * K.mzd - K.b_w * K.S * K.Cyd) / K.D_w);
  const V d[5] = {vx * w, -e.v * e.v * e.alpha, -e.v * w, e.st, e.ct};
  V dbar[5], phi_term(0.0);
  for (int j = 0; j < 5; ++j) dbar[j] = d[j] / K.scale[j], phi_term += X[8 + j] * dbar[j];
  const V num = z2r_dot - f3 - K.c * e2 - e1 - phi_term - K.k * s - K.qs * s / (math::abs(s) + K.delta);
  e.u_cmd = math::clamp(num / g3, V(-1000.0 * K.dmax), V(1000.0 * K.dmax));
  const V mu = math::clamp((1.1 * K.dmax - math::abs(e.u_cmd)) / (0.1 * K.dmax), V(0.0), V(1.0));
  for (int j = 0; j < 5; ++j) {
    const V r = mu * K.gamma * dbar[j] * s;
    const auto stop = ((X[8 + j] >= K.phimax) & (r > 0.0)) | ((X[8 + j] <= -K.phimax) & (r < 0.0));
    e.dph[j] = math::select(stop, V(0.0), r);
  }
}

/// The closed loop's derivative with the held elevator u; sigma and s_b per lane (1, 0 out of
/// the crossing).
HAND_INLINE void rhs(const Constants& K, const LaneParams& P, double thc, const V* X, V u, V sigma, V s_b,
                     const Stage& e, V* dX) {
  const V vx = X[0], vy = X[1], w = X[2];
  const V m11 = K.m + sigma * K.l11, a = K.m + sigma * P.l22, b = (K.m * K.xc) + sigma * K.l26;
  const V cc = K.Jz + sigma * P.l66;
  const V B = sigma * K.Bw, dG = K.G - B;
  const V q = 0.5 * K.rho * e.v * e.v, qv = 0.5 * K.rho * e.v;
  const V Fx = K.T0 - q * (K.S * K.Cx) - dG * e.ct + K.m * (vy * w + K.xc * w * w);
  const V Fy = q * K.S * (P.Cya * e.alpha + K.Cyd * u) + qv * (K.S * K.L * K.Cyw) * w + dG * e.st - K.m * vx * w;
  const V Mz = q * (K.S * K.L) * (P.mza * e.alpha + K.mzd * u) + qv * (K.S * K.L * K.L * K.mzw) * w +
               K.G * (K.yc * e.ct + K.xc * e.st) - s_b * B * e.st - (K.m * K.xc) * vx * w;
  const V D = a * cc - b * b;
  dX[0] = Fx / m11;
  dX[1] = (cc * Fy - b * Mz) / D;
  dX[2] = (a * Mz - b * Fy) / D + (K.pert_f3 + K.pert_g3 * u);
  dX[3] = w;
  dX[4] = vx * e.ct - vy * e.st;
  dX[5] = vx * e.st + vy * e.ct;
  dX[6] = X[7];
  dX[7] = -K.k1 * X[6] - K.k2 * X[7] + K.k1 * thc;
  for (int j = 0; j < 5; ++j) dX[8 + j] = e.dph[j];
}

/// Per lane: 0 submerged, 1 crossing, 2 clear of the water (sign check of the surface heights).
HAND_INLINE V regime_of(const Constants& K, V x0, V ct) {
  const V half = 0.5 * K.L * math::abs(ct), h = x0 - K.xs;
  return math::select(h + half < 0.0, V(0.0), math::select(h - half < 0.0, V(1.0), V(2.0)));
}

/// 4 runs from t = 0 to t_end; rms (time-weighted, trapezoid) and max of |e1| of each.
template <class Math>
HAND_INLINE void run_group(const Constants& K, const LaneParams& P, double dt, long n_steps, double* rms,
                           double* max_e1) {
  constexpr int N = 13;
  V X[N], Y[N], k1v[N], k2v[N], k3v[N], k4v[N];
  for (int j = 0; j < N; ++j) X[j] = V(K.x0[j]);
  V st, ct;
  Math::sincos(X[3], st, ct);
  V regime = regime_of(K, X[4], ct);
  V sum_e2(0.0), max_e(0.0);
  Stage e0, e;
  double thc_next = 0.0;
  for (long i = 0; i <= n_steps; ++i) {
    const double t = static_cast<double>(i) * dt;
    const double thc = i == 0 ? K.A * std::sin(K.w_cmd * t) : thc_next;
    law<Math>(K, thc, X, e0);  // the sample (held over the step) and the first stage
    const V u = math::clamp(e0.u_cmd, V(-K.dmax), V(K.dmax));
    const V e1 = X[3] - X[6];
    const double weight = i == 0 || i == n_steps ? 0.5 : 1.0;  // the kernel's trapezoid
    sum_e2 += weight * (e1 * e1);
    max_e = math::max(max_e, math::abs(e1));
    if (i == n_steps) break;
    V sigma = math::select(regime == 0.0, V(1.0), V(0.0)), s_b(0.0);
    if (math::any(regime == 1.0)) {
      const V cr = math::clamp(0.5 + (K.xs - X[4]) / (K.L * math::abs(e0.ct)), V(0.0), V(1.0));
      const V sb = math::select(e0.ct > 0.0, V(1.0), V(-1.0)) * (cr - 1.0) * (0.5 * K.L);
      sigma = math::select(regime == 1.0, cr, sigma);
      s_b = math::select(regime == 1.0, sb, s_b);
    }
    const double thc_mid = K.A * std::sin(K.w_cmd * (t + 0.5 * dt));
    thc_next = K.A * std::sin(K.w_cmd * (t + dt));
    rhs(K, P, thc, X, u, sigma, s_b, e0, k1v);
    for (int j = 0; j < N; ++j) Y[j] = X[j] + (0.5 * dt) * k1v[j];
    law<Math>(K, thc_mid, Y, e), rhs(K, P, thc_mid, Y, u, sigma, s_b, e, k2v);
    for (int j = 0; j < N; ++j) Y[j] = X[j] + (0.5 * dt) * k2v[j];
    law<Math>(K, thc_mid, Y, e), rhs(K, P, thc_mid, Y, u, sigma, s_b, e, k3v);
    for (int j = 0; j < N; ++j) Y[j] = X[j] + dt * k3v[j];
    law<Math>(K, thc_next, Y, e), rhs(K, P, thc_next, Y, u, sigma, s_b, e, k4v);
    for (int j = 0; j < N; ++j) X[j] += (dt / 6.0) * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
    Math::sincos(X[3], st, ct);
    regime = regime_of(K, X[4], ct);
  }
  const V r = math::sqrt(sum_e2 / static_cast<double>(n_steps));
  r.store(rms);
  max_e.store(max_e1);
}

/// All runs, 4 at a time (a last partial vector repeats its last run).
template <class Math>
HAND_INLINE void run_all(const Constants& K, const RowMatrix& values, double dt, long n_steps, double* rms,
                         double* max_e1) {
  const long n = values.rows();
  for (long r0 = 0; r0 < n; r0 += 4) {
    double p[4][4], out_rms[4], out_max[4];
    for (int l = 0; l < 4; ++l)
      for (int j = 0; j < 4; ++j) p[j][l] = values(std::min(r0 + l, n - 1), j);
    const LaneParams P{V::load(p[0]), V::load(p[1]), V::load(p[2]), V::load(p[3])};
    run_group<Math>(K, P, dt, n_steps, out_rms, out_max);
    for (int l = 0; l < 4 && r0 + l < n; ++l) rms[r0 + l] = out_rms[l], max_e1[r0 + l] = out_max[l];
  }
}

// The loop as one might write it for speed (fused multiply-adds), and with hsuv's operations.
__attribute__((target("avx2,fma"), optimize("fp-contract=fast"), noinline)) void hand_glibc(
    const Constants& K, const RowMatrix& values, double dt, long n_steps, double* rms, double* max_e1) {
  run_all<GlibcVectorMath>(K, values, dt, n_steps, rms, max_e1);
}
__attribute__((target("avx2"), optimize("fp-contract=off"), noinline)) void hand_hsuv(
    const Constants& K, const RowMatrix& values, double dt, long n_steps, double* rms, double* max_e1) {
  run_all<HsuvMath>(K, values, dt, n_steps, rms, max_e1);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double max_relative_difference(const std::vector<double>& a, const Eigen::Ref<const Eigen::VectorXd>& b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, std::abs(a[i] - b(static_cast<Eigen::Index>(i))) / std::abs(b(static_cast<Eigen::Index>(i))));
  return worst;
}

void BM_LanesHandPaired(benchmark::State& state) {
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    state.SkipWithError("the hand-written loop needs AVX2 and FMA");
    return;
  }
  const ScenarioConfig c = fig3();
  const int n = n_runs();
  const RowMatrix values = sampled_values(c, n);
  const Constants K(c);
  const double dt = c.options.dt;
  const long n_steps = std::lround(c.options.t_end / dt);
  BatchOptions o;
  o.engine = "lanes";
  o.num_threads = 1;
  std::vector<double> rms(n), max_e1(n), rms_hsuv(n), max_hsuv(n);
  std::vector<double> t_lanes, t_hand, t_hand_hsuv;
  BatchResult kernel;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    kernel = run_batch(c, kNames, values, o);
    auto t1 = std::chrono::steady_clock::now();
    hand_glibc(K, values, dt, n_steps, rms.data(), max_e1.data());
    auto t2 = std::chrono::steady_clock::now();
    hand_hsuv(K, values, dt, n_steps, rms_hsuv.data(), max_hsuv.data());
    auto t3 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(rms.data());
    benchmark::DoNotOptimize(rms_hsuv.data());
    t_lanes.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    t_hand.push_back(std::chrono::duration<double, std::nano>(t2 - t1).count());
    t_hand_hsuv.push_back(std::chrono::duration<double, std::nano>(t3 - t2).count());
  }
  const double evals = 4.0 * static_cast<double>(n_steps) * n;
  std::vector<double> r_hand, r_hand_hsuv;
  for (std::size_t i = 0; i < t_lanes.size(); ++i)
    r_hand.push_back(t_lanes[i] / t_hand[i]), r_hand_hsuv.push_back(t_lanes[i] / t_hand_hsuv[i]);
  const auto column = [&](const char* name) {
    const auto it = std::find(kernel.metric_names.begin(), kernel.metric_names.end(), name);
    return kernel.metrics.col(static_cast<Eigen::Index>(it - kernel.metric_names.begin()));
  };
  state.counters["lanes_ns_per_eval"] = median(t_lanes) / evals;
  state.counters["hand_ns_per_eval"] = median(t_hand) / evals;
  state.counters["hand_hsuv_ns_per_eval"] = median(t_hand_hsuv) / evals;
  state.counters["lanes_over_hand"] = median(r_hand);
  state.counters["lanes_over_hand_hsuv"] = median(r_hand_hsuv);
  state.counters["rms_e1_rel_diff_hand"] = max_relative_difference(rms, column("rms_e1"));
  state.counters["rms_e1_rel_diff_hand_hsuv"] = max_relative_difference(rms_hsuv, column("rms_e1"));
  state.counters["max_e1_rel_diff_hand"] = max_relative_difference(max_e1, column("max_e1"));
  state.counters["max_e1_rel_diff_hand_hsuv"] = max_relative_difference(max_hsuv, column("max_e1"));
}
BENCHMARK(BM_LanesHandPaired)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
#endif

}  // namespace
