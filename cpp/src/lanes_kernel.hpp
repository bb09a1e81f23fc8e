// The lanes kernel's group, its one-lane system at the surface and its driver (see lanes.hpp),
// private to the kernel's translation units: lanes.cpp (the public class) and one file per
// integrator (lanes_rk4.cpp, lanes_dopri5.cpp, lanes_dop853.cpp), so the three instances of the
// kernel compile in parallel. The physics and the laws are plant.hpp's, laws.hpp's,
// perturbation.hpp's and reference.hpp's templates instantiated on Batch (scalar.hpp): a lane
// computes exactly the operations of the double instance the scalar path runs, so a run's
// numbers are the scalar path's, bit for bit.
//
// Far from the surface a lane is in water or in air, where the plant and the controller's model
// are fixed media (plant.hpp: FixedMediumT): the group steps 4 lanes per vector (RK4, or one
// DOPRI5 or DOP853 trial per lane with its own step size, accepted or rejected lane by lane). In
// the crossing between its events a lane's plant takes the general form (M(sigma)^-1, the
// wetted fraction's rate) in the same RK4 group steps. A lane whose next step could meet a surface
// event goes through the integrator's own driver (events, exact re-steps) on a one-lane system
// that calls the double Model and Controller, as the scalar path.
//
// Everything below the declarations is in an unnamed namespace: each translation unit has its
// own copy of what it instantiates (the group steps carry target clones, which must not be
// merged across units).
#pragma once

#include "hsuv/lanes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "hsuv/controllers.hpp"
#include "hsuv/integrators.hpp"
#include "hsuv/laws.hpp"
#include "hsuv/metrics.hpp"
#include "hsuv/plant.hpp"

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(HSUV_NO_CLONES)
#define HSUV_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HSUV_CLONES
#endif

// GCC notes (-Wpsabi) that a function passing or returning a 32-byte vector by value has a
// different calling convention with and without AVX. No such call exists here: every function
// and lambda with a Batch in its signature is forced inline (HSUV_INLINE, HSUV_LAMBDA), so each
// clone has its own copy (.ci/run checks that a -O0 build of the kernel's files defines no function with
// a vector in its signature). The note is therefore moot and silenced.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace hsuv {

namespace lanes_detail {

/// What a method's driver reads of the LanesKernel.
struct KernelSettings {
  const ScenarioConfig& base;
  double settle_band;
  bool perturbation_structured, perturbation_moment;
};
using NextRun = std::function<long()>;
using BuildRun = std::function<void(long, ScenarioConfig&)>;
using RunDone = std::function<void(long, const LaneRunResult&)>;
using RunFailed = std::function<void(long, const std::exception&)>;

/// The batch on one thread with RK4, DOPRI5 or DOP853 (LanesKernel::run; one file each).
void run_rk4(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
             const RunFailed& failed, Interrupt* interrupt);
void run_dopri5(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
                const RunFailed& failed, Interrupt* interrupt);
void run_dop853(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
                const RunFailed& failed, Interrupt* interrupt);

/// A run on the scalar path, for the metrics (a run the kernel hands back, or cannot take).
LaneRunResult run_scalar(const ScenarioConfig& c, double band, Interrupt* interrupt);

}  // namespace lanes_detail

namespace {

using namespace lanes_detail;


constexpr int W = LanesKernel::kLanes;
#ifndef HSUV_LANES_VW
#define HSUV_LANES_VW 4
#endif
constexpr int VW = HSUV_LANES_VW;  // lanes per vector (8 spills on AVX2 and is 2.5x slower)
using B = Batch<VW>;
static_assert(W % VW == 0, "whole vectors per group");
constexpr double kInf = std::numeric_limits<double>::infinity();

template <class V>
HSUV_INLINE V load(const double* p) {
  if constexpr (std::is_same_v<V, double>) {
    return *p;
  } else {
    return V::load(p);
  }
}
HSUV_INLINE void store(double* p, double v) { *p = v; }
HSUV_INLINE void store(double* p, B v) { v.store(p); }

/// Settings shared by every run of a batch (no parameter name can change them).
struct Uniform {
  LawOptions law;
  bool thrust_ramp = false;
  Hydrodynamics hydrodynamics = Hydrodynamics::Linear;
  ModelOptions model;  // the base's: a lane takes crossing steps in vectors only with the same (crossing_in_vectors)
  bool perturbation_structured = false, perturbation_moment = false, perturbation_density_scaled = true;
  Command command;
  ReferenceModel reference;
  double dt = 1e-3, t_end = 10, v_min = 0.5, omega_max = 50;
  double settle_band = 0.0;
  StepperOptions so;
  bool adaptive = false;    // DOPRI5 or DOP853 (else RK4)
  bool continuous = false;  // the law is evaluated at every stage (DOPRI5's default hold)
};

/// What a lane in water or air reads: the fixed media of its regime and its run's numbers.
template <class T>
struct LaneCoefficientsT {
  FixedMediumT<T> plant, controller;
  T thrust0, thrust_rate, delta_max, saturated;  // saturated: (1 - 1e-9) delta_max (metrics)
  LawCoefficientsT<T> law;
  PerturbationCoefficientsT<T> perturbation;

  template <class Self, class F>
  static void for_each_field(Self& s, F&& f) {
    FixedMediumT<T>::for_each_field(s.plant, f);
    FixedMediumT<T>::for_each_field(s.controller, f);
    f(s.thrust0), f(s.thrust_rate), f(s.delta_max), f(s.saturated);
    LawCoefficientsT<T>::for_each_field(s.law, f);
    PerturbationCoefficientsT<T>::for_each_field(s.perturbation, f);
  }
};

/// Lane `i` of a vector of coefficients (LaneCoefficientsT, PlantCoefficientsT) set from one
/// run's (the fields in their one order).
template <template <class> class Coefficients>
inline void pack(Coefficients<B>& dst, int i, const Coefficients<double>& src) {
  constexpr int kMaxFields = 256;
  const double* values[kMaxFields];
  int n = 0;
  Coefficients<double>::for_each_field(src, [&](const double& x) {
    if (n < kMaxFields) values[n] = &x;
    ++n;
  });
  if (n > kMaxFields) throw std::logic_error("lanes: a run has more coefficients than pack() holds");
  n = 0;
  Coefficients<B>::for_each_field(dst, [&](B& x) { x.set(i, *values[n++]); });
}

/// The seas of a vector's lanes in water (nullptr: still water, or a lane in air) and their
/// still levels x_s.
struct VectorSeas {
  const Sea* sea[VW];
  double x_s[VW];
};

/// The lanes' kinematics relative to the water at their CB (Model::sea_body_derivatives in water):
/// each lane's sea is evaluated lane by lane by the double code of the single run (the sum over
/// the wave components dominates a sea run's cost); lanes without a sea keep k exactly.
HSUV_INLINE physics::RelativeFlowT<B> lane_flow(const VectorSeas& s, const B& t, const KinematicsT<B>& k,
                                                math::Mask<B>& in_sea) {
  WaterFlowT<B> w;
  B has(0.0);
  for (int i = 0; i < VW; ++i) {
    if (s.sea[i] == nullptr) continue;
    const WaterFlowT<double> wi = s.sea[i]->flow(k.x0[i] - s.x_s[i], k.y0[i], t[i]);
    w.u_x0.set(i, wi.u_x0);
    w.u_y0.set(i, wi.u_y0);
    w.a_x0.set(i, wi.a_x0);
    w.a_y0.set(i, wi.a_y0);
    has.set(i, 1.0);
  }
  in_sea = has != 0.0;
  physics::RelativeFlowT<B> r = physics::relative_flow(k, w);
  r.flow.vx = math::select(in_sea, r.flow.vx, k.vx);
  r.flow.vy = math::select(in_sea, r.flow.vy, k.vy);
  r.flow.v = math::select(in_sea, r.flow.v, k.v);
  r.flow.alpha = math::select(in_sea, r.flow.alpha, k.alpha);
  return r;
}

/// x * 0 is 0 exactly for a finite x: one sum tells whether a row's values are all finite (v^2
/// stands for v and alpha; a row that is not goes to the scalar path, which counts them).
template <class T>
HSUV_INLINE T row_probe(const T& t, const T* x, const T& held, const T& theta_c) {
  T sum = t + held + theta_c;
  for (int i = 0; i < 8; ++i) sum += x[i];
  return sum * 0.0;
}

/// One evaluation of the closed loop in a fixed medium: ClosedLoopSystem::rhs of the scalar path
/// (and, with `sample`, its sample: held = clamp(delta_cmd)), on any scalar.
/// `theta_c` is the command at t: computed here unless `have_theta_c` (stages at the same time
/// share it, as the scalar path's CommandCache does). `seas`: the lanes' seas, or nullptr if no
/// lane of the vector is in a sea's water. `crossing_plant`: the lanes' whole plants if a lane
/// of the vector is in the crossing (`crossing` 1 there), else nullptr: such a lane's plant takes
/// the general form of the crossing (Model::body_derivatives), the others the fixed medium.
/// `alpha` (if given) receives the flow angle of x (the log row's). `WithCrossing` false (the
/// adaptive lanes, which cross in the one-lane system) leaves the general form out of the code.
template <class Law, int N, bool WithCrossing, class T>
HSUV_INLINE void evaluate(const Uniform& u, const LaneCoefficientsT<T>& c, const VectorSeas* seas, const T& t,
                          const T* x, bool sample, T& held, T* dx, T& theta_c, bool have_theta_c,
                          const PlantCoefficientsT<T>* crossing_plant, const T& crossing, T* alpha = nullptr) {
  const KinematicsT<T> k = KinematicsT<T>::of_body(x);
  if (alpha != nullptr) *alpha = k.alpha;
  if (!have_theta_c) theta_c = physics::command_value(u.command, t);
  const T tc = theta_c;
  const T z1r = x[6], z2r = x[7];
  const T z2r_dot = physics::reference_accel(u.reference, z1r, z2r, tc);
  LawTermsT<T> terms;
  laws::regressor(k, terms.d);  // the law's and the perturbation's
  if (N > 0 || sample) {  // a law without states is needed only at the sample
    terms.e1 = x[3] - z1r;
    terms.e2 = x[2] - z2r;
    terms.z2r_dot = z2r_dot;
    terms.pc = physics::fixed_pitch_channel(c.controller, u.hydrodynamics, k);
    terms.rho_ratio = c.controller.rho_ratio;
    const LawOutputT<T> out = Law::template law_of<N>(c.law, u.law, terms, x + 8, dx + 8);
    if (sample) held = math::clamp(out.delta_cmd, T(-c.delta_max), c.delta_max);
  }
  const T thrust_now = u.thrust_ramp ? T(c.thrust0 + c.thrust_rate * t) : c.thrust0;
  BodyAccelerationT<T> a;
  if (seas != nullptr) {
    math::Mask<T> in_sea;
    const physics::RelativeFlowT<T> r = lane_flow(*seas, t, k, in_sea);
    a = physics::fixed_acceleration(c.plant, u.hydrodynamics, thrust_now, k, r.flow, held);
    BodyAccelerationT<T> with_water = a;
    physics::add_water_acceleration(c.plant, r.a_x, r.a_y, with_water);
    a.n0 = math::select(in_sea, with_water.n0, a.n0);
    a.n1 = math::select(in_sea, with_water.n1, a.n1);
    a.n2 = math::select(in_sea, with_water.n2, a.n2);
  } else {
    a = physics::fixed_acceleration(c.plant, u.hydrodynamics, thrust_now, k, held);
  }
  T rho_ratio = c.plant.rho_ratio;
  if constexpr (WithCrossing) {
    if (crossing_plant != nullptr) {  // the crossing (in still water, the wetted-length model)
      const PlantCoefficientsT<T>& pc = *crossing_plant;
      const MediumT<T> med = physics::medium(pc, u.model.density, physics::crossing_immersion(pc, k));
      const BodyAccelerationT<T> general = physics::general_acceleration(
          pc, u.model, thrust_now, k, med, physics::crossing_sigma_rate(pc, k), held);
      const math::Mask<T> in_crossing = crossing != 0.0;
      a.n0 = math::select(in_crossing, general.n0, a.n0);
      a.n1 = math::select(in_crossing, general.n1, a.n1);
      a.n2 = math::select(in_crossing, general.n2, a.n2);
      a.i02 = math::select(in_crossing, general.i02, a.i02);
      a.i12 = math::select(in_crossing, general.i12, a.i12);
      a.i22 = math::select(in_crossing, general.i22, a.i22);
      rho_ratio = math::select(in_crossing, T(med.rho / pc.rho_water), rho_ratio);  // the scalar path's r
    }
  } else {
    (void)crossing_plant;
    (void)crossing;
  }
  PlantInputT<T> input;
  input.delta_e = held;
  input.pitch_accel = physics::perturbation_accel(c.perturbation, u.perturbation_structured,
                                                  u.perturbation_density_scaled, c.perturbation.delta_f3,
                                                  c.perturbation.delta_g3, t, terms.d, rho_ratio, held);
  if (u.perturbation_moment) input.moment = physics::perturbation_moment(c.perturbation, t);
  physics::body_rates(a, input, u.perturbation_moment, k, dx);
  dx[6] = z2r;
  dx[7] = z2r_dot;
}

// ------------------------------------------------------------------------------------------------

/// Whether a run's RK4 steps in the crossing can be group steps: evaluate's general form is
/// Model::body_derivatives there for the wetted-length model in still water, with the batch's
/// model options, and a controller whose model does not follow the immersion (water or air;
/// the scheduled model's pitch channel is the general one). Not DOPRI5 and DOP853: at their
/// tolerances almost every step in the crossing is within reach of one of its events (paper-fig3,
/// DOPRI5 at rtol 1e-8: 20 steps in the crossing, 27 near its events).
inline bool crossing_in_vectors(const Uniform& u, const ScenarioConfig& c, const Model& plant,
                                const Controller& controller) {
  const ModelOptions& m = c.model;
  const ControllerModel law_model = static_cast<const ModelBasedController&>(controller).controller_model();
  return !u.adaptive && !plant.sea().active() && m.exit_model == ExitModel::WettedLength &&
         m.density == u.model.density &&
         m.hydrodynamics == u.model.hydrodynamics && (m.kappa != 0.0) == (u.model.kappa != 0.0) && !m.yc_inertia &&
         !u.model.yc_inertia && (law_model == ControllerModel::Water || law_model == ControllerModel::Air);
}

inline Uniform make_uniform(const ScenarioConfig& c, const std::vector<std::string>& names, double band) {
  Uniform u;
  const std::shared_ptr<const Controller> ctrl = make_controller(c);
  const auto& law = static_cast<const ModelBasedController&>(*ctrl);
  u.law = law.law_options();
  u.law.lyapunov = false;  // no V in the kernel's metrics
  u.thrust_ramp = c.plant_vehicle.thrust.kind == Thrust::Kind::Ramp;
  u.hydrodynamics = c.model.hydrodynamics;  // plant and controller model share the options
  u.model = c.model;
  const Perturbation& pt = c.perturbation;
  u.perturbation_density_scaled = pt.density_scaled;
  bool structured = pt.structured();
  bool moment = pt.moment_bias != 0.0 || pt.moment_amplitude != 0.0;
  for (const auto& n : names) {
    if (n.rfind("perturbation.delta_k3", 0) == 0 || n == "perturbation.phi_amplitude") structured = true;
    if (n == "perturbation.moment_bias" || n == "perturbation.moment_amplitude") moment = true;
  }
  u.perturbation_structured = structured;
  u.perturbation_moment = moment;
  u.command = c.command;
  u.reference = c.reference;
  const SimulationOptions& o = c.options;
  u.dt = o.dt;
  u.t_end = o.t_end;
  u.v_min = o.v_min;
  u.omega_max = o.omega_max;
  u.settle_band = band;
  u.so.rtol = o.rtol;
  u.so.atol = o.atol;
  u.so.h_max = o.max_step;
  u.so.dt = o.dt;
  u.so.max_steps = o.max_steps;
  u.so.event_tol = o.event_tol;
  u.adaptive = o.integrator != IntegratorKind::Rk4;
  u.continuous = o.continuous_control();
  return u;
}

/// One run in flight: its plant and controller (the scalar path's objects) and its numbers.
struct Run {
  ScenarioConfig config;
  std::unique_ptr<Model> plant;
  std::shared_ptr<const Controller> controller;
  PerturbationCoefficientsT<double> perturbation{};
  MetricsSettings metrics{};
  bool perturbed = false, structured = false;

  /// The lane's coefficients in a regime (water or air): the plant's and the controller's
  /// fixed media, as Model::body_derivatives and ModelBasedController::pitch_channel pick them.
  LaneCoefficientsT<double> coefficients(Regime regime) const {
    const auto& law = static_cast<const ModelBasedController&>(*controller);
    const PlantCoefficients& p = plant->coefficients();
    const PlantCoefficients& n = law.model().coefficients();
    const bool controller_air = law.controller_model() == ControllerModel::Air ||
                                (law.controller_model() == ControllerModel::Scheduled && regime == Regime::Air);
    LaneCoefficientsT<double> c{};
    c.plant = regime == Regime::Air ? p.dry : p.wet;
    c.controller = controller_air ? n.dry : n.wet;
    c.thrust0 = p.thrust0;
    c.thrust_rate = p.thrust_rate;
    c.delta_max = plant->vehicle().delta_max;
    c.saturated = (1.0 - 1e-9) * c.delta_max;
    c.law = law.coefficients();
    c.perturbation = perturbation;
    return c;
  }
};

template <class Law, int N>
struct Group {
  static constexpr int D = 8 + N;  // body state, z1r, z2r, controller states
  const Uniform& u;
  LaneCoefficientsT<B> coefficients[W / VW];
  PlantCoefficientsT<B> plant[W / VW];  // the lanes' whole plants: the general form of the crossing
  MetricsAccumulatorT<B> metrics[W / VW];
  alignas(64) double X[D][W];
  // probe: 0 if the step's log row and its end point (RK4; DOPRI5 and DOP853: the trial's y1) are
  // finite, else NaN; fsal_probe: the same for the FSAL stage f(t_next, y1) of a trial
  alignas(64) double t[W], h[W], held[W], probe[W], fsal_probe[W];
  alignas(64) double length[W], surface[W];  // twice the surface's reach (lane_length) and x_s
  // RK4: in_air 1 for a lane in air (else in water); after a group step lands 1 where the run
  // reached t_end, failed 1 where a check of the end point failed (non-finite, below v_min,
  // above omega_max, or across the surface: the scalar path takes the run), attention 1 where
  // the driver has work (the lane is to be filled, failed, lands, or its next step could reach
  // the surface), else 0: h and t are then planned already (an idle lane, whose group has no
  // run left to fill it, stays idle). command_ready 1 where theta_c_next holds the
  // command at the lane's t (its last stage's).
  alignas(64) double in_air[W], lands[W], failed[W], attention[W], command_ready[W];
  // exact_reach: 1 for the wetted-length model in still water, whose events are the three
  // surface heights of LaneSystem::heights_far and whose regime tells their signs (the surface
  // test may use the attitude; in switch mode the regime is the CB's side). RK4: crossing 1 for a
  // lane in the crossing regime (its group steps take the plant's general form);
  // crossing_in_vectors: the lane's run can take such steps (crossing_in_vectors()).
  alignas(64) double exact_reach[W], crossing[W];
  bool crossing_in_vectors[W];
  const Sea* sea[W];  // the run's sea (nullptr in still water)
  Regime regime[W];
  alignas(64) double active[W];  // 1 for a lane with a run, 0 for an idle one (a vector for plan_next_step)
  long run_id[W];
  long steps[W], one_lane_steps[W];  // accepted steps, and of them the one-lane system's
  Run run[W];
  // DOPRI5 and DOP853 (adaptive lanes): each lane's step-size control and the stages it keeps
  // between trials. At an accepted point `row_due` = 1 (its log row is next), `fresh` = 1 if
  // K0 = f(t, x) must be evaluated (a new run, after the one-lane system, or a new sample).
  // K_next = f(t_next, y1): the next step's first stage (FSAL); t_next: where the trial ends.
  alignas(64) double K0[D][W], Y1[D][W], K_next[D][W];
  alignas(64) double err[W], theta_c[W], held_next[W], theta_c_next[W], fresh[W], row_due[W], t_next[W];
  detail::StepControl control[W];
  detail::Trial trial[W];
  bool last_rejected[W];

  explicit Group(const Uniform& uu) : u(uu) {
    LaneCoefficientsT<double> idle{};  // finite numbers for idle lanes (their results are never read)
    LaneCoefficientsT<double>::for_each_field(idle, [](double& x) { x = 1.0; });
    PlantCoefficientsT<double> idle_plant{};
    PlantCoefficientsT<double>::for_each_field(idle_plant, [](double& x) { x = 1.0; });
    for (int l = 0; l < W; ++l) {
      pack(coefficients[l / VW], l % VW, idle);
      pack(plant[l / VW], l % VW, idle_plant);
      exact_reach[l] = crossing[l] = 0.0;
      crossing_in_vectors[l] = false;
      for (int i = 0; i < D; ++i) X[i][l] = 0.0;
      X[0][l] = 1.0;
      t[l] = h[l] = held[l] = probe[l] = fsal_probe[l] = 0.0;
      length[l] = 1.0;
      surface[l] = 0.0;
      in_air[l] = lands[l] = failed[l] = command_ready[l] = 0.0;
      attention[l] = 1.0;
      sea[l] = nullptr;
      regime[l] = Regime::Submerged;
      active[l] = 0.0;
      run_id[l] = -1;
      steps[l] = one_lane_steps[l] = 0;
      for (int i = 0; i < D; ++i) K0[i][l] = Y1[i][l] = K_next[i][l] = 0.0;
      err[l] = theta_c[l] = held_next[l] = theta_c_next[l] = t_next[l] = 0.0;
      fresh[l] = row_due[l] = 1.0;
      control[l] = detail::StepControl{};
      trial[l] = detail::Trial{};
      last_rejected[l] = false;
    }
  }
  /// Lane l's metrics as a run of its own, and back.
  MetricsAccumulator lane_metrics(int l) const {
    MetricsAccumulator m;
    MetricsAccumulatorT<B>::for_each_field_of([&](const B& b, double& d) { d = b[l % VW]; }, metrics[l / VW], m);
    return m;
  }
  void set_lane_metrics(int l, const MetricsAccumulator& m) {
    MetricsAccumulatorT<B>::for_each_field_of([&](B& b, const double& d) { b.set(l % VW, d); }, metrics[l / VW], m);
  }
  void set_regime(int l, Regime r) {
    regime[l] = r;
    in_air[l] = r == Regime::Air ? 1.0 : 0.0;
    crossing[l] = r == Regime::Crossing ? 1.0 : 0.0;
    pack(coefficients[l / VW], l % VW, run[l].coefficients(r));
  }
  /// The seas of the vector of lanes [l, l + VW) in water, in `out`; nullptr if it has none (the
  /// sea acts in water only: the plant in air has no sea terms).
  const VectorSeas* vector_seas(int l, VectorSeas& out) const {
    bool any = false;
    for (int i = 0; i < VW; ++i) any = any || sea[l + i] != nullptr;
    if (!any) return nullptr;  // still water in every lane: the common case, in a few loads
    any = false;
    for (int i = 0; i < VW; ++i) {
      out.sea[i] = regime[l + i] == Regime::Submerged ? sea[l + i] : nullptr;
      out.x_s[i] = surface[l + i];
      any = any || out.sea[i] != nullptr;
    }
    return any ? &out : nullptr;
  }
};

/// Twice the largest height of a point of the hull over the still level that the surface can
/// reach: the hull's reach from its CB, the sea's largest elevation and, for the strip model's
/// rims against a sloping surface, r times the largest slope.
inline double lane_length(const Model& plant) {
  const Sea& sea = plant.sea();
  return 2.0 * (plant.surface_reach() + sea.max_elevation() + plant.strip_hull().radius * sea.max_slope());
}

/// The one-lane system at the surface: the integrator's own driver (events, exact re-steps) on
/// the scalar path's right-hand side (ClosedLoopSystem::rhs: the double Model and controller).
template <class Law, int N>
struct LaneSystem : SystemBase {
  static constexpr int D = 8 + N;  // body state, z1r, z2r, controller states
  const Uniform& u;
  const Run& run;
  const Model& plant;
  const Law& ctrl;
  MetricsAccumulator metrics;
  double held = 0.0;
  bool row_not_finite = false;
  Regime regime = Regime::Submerged, pending = Regime::Submerged;
  bool has_pending = false, handback = false;
  bool exact_reach, crossing_in_vectors;  // as the group's
  CommandCache command;  // as the scalar path's closed loop

  LaneSystem(const Uniform& uu, const Group<Law, N>& g, int l)
      : u(uu),
        run(g.run[l]),
        plant(*g.run[l].plant),
        ctrl(static_cast<const Law&>(*g.run[l].controller)),
        metrics(g.lane_metrics(l)),
        exact_reach(g.exact_reach[l] != 0.0),
        crossing_in_vectors(g.crossing_in_vectors[l]) {
    held = g.held[l];
    regime = g.regime[l];
  }

  ControlInput control_input(double t, const StateVector& X) {  // ClosedLoopSystem::fill_control_input
    ControlInput in;
    in.set(t, X.data(), regime, [this](double time) { return command.at(run.config.command, time); },
           run.config.reference);
    return in;
  }
  int dim() const { return D; }
  void rhs(double t, const StateVector& X, StateVector& dX) {
    const ControlInput in = control_input(t, X);
    double applied = held;
    if (u.continuous) {  // the law at every stage (ClosedLoopSystem::rhs without a hold)
      const ControlOutput out = ctrl.Law::evaluate(in, X.data() + 8, N > 0 ? dX.data() + 8 : nullptr);
      const double dmax = plant.vehicle().delta_max;
      applied = std::clamp(out.delta_cmd, -dmax, dmax);
    } else if constexpr (N > 0) {
      ctrl.Law::evaluate(in, X.data() + 8, dX.data() + 8);
    }
    PlantInput input;
    input.delta_e = applied;
    if (run.perturbed) {
      const double r = plant.medium(plant.immersion_at(t, in.kin, regime)).rho / plant.environment().rho_water;
      input = run.config.perturbation.input(run.perturbation, run.structured, t, in.kin, r, applied);
    }
    plant.body_derivatives(t, in.kin, input, regime, dX.data());
    dX[6] = X[7];
    dX[7] = in.z2r_dot;
  }
  int num_events() const { return plant.num_surface_events(); }
  void event_values(double t, const StateVector& X, double* g) const {
    const auto heights = plant.surface_heights(t, X.data());
    for (int i = 0; i < 3; ++i) g[i] = heights[i];
    if (plant.has_fin_events()) {
      const auto fins = plant.fin_heights(t, X.data());
      g[3] = fins[0];
      g[4] = fins[1];
    }
  }
  int event_direction(int) const { return 0; }
  template <class Stepper>
  bool event_rate_bounds(const Stepper& s, double* R) const {  // ClosedLoopSystem's
    plant.surface_event_rates(s.derivative_bound(4), s.derivative_bound(3), s.derivative_bound(5), R);
    return true;
  }
  /// As ClosedLoopSystem: with an adaptive stepper an event that changes no regime is recorded
  /// at the dense output (no re-step).
  bool event_is_record_only(int i, int direction) const {
    return u.adaptive && plant.regime_after(regime, i, direction) == regime;
  }
  EventAction on_event(int i, double t, StateVector& X, int direction) {
    metrics.event(i, direction, t, std::sqrt(X[0] * X[0] + X[1] * X[1]));
    const Regime next = plant.regime_after(regime, i, direction);
    if (next == regime) return EventAction::Continue;
    if (plant.options().exit_model == ExitModel::Switch) plant.apply_switch_jump(X.data(), next == Regime::Air);
    pending = next;
    has_pending = true;
    return EventAction::Restart;
  }
  /// Whether the held input changed (ClosedLoopSystem::begin_step: with continuous control it
  /// never does, and DOPRI5 keeps its FSAL stage).
  bool begin_step(double t, const StateVector& X) {
    const double before = held;
    sample_and_row(t, X);
    return !u.continuous && !(held == before);
  }
  void sample_and_row(double t, const StateVector& X) {  // ClosedLoopSystem::sample_if_due + append_row
    const ControlInput in = control_input(t, X);
    double xc_dot[5];
    const ControlOutput out = ctrl.Law::evaluate(in, X.data() + 8, N > 0 ? xc_dot : nullptr);
    const double dmax = plant.vehicle().delta_max;
    held = std::clamp(out.delta_cmd, -dmax, dmax);
    const double x[8] = {X[0] * X[0] + X[1] * X[1], X[1], X[2], X[3], X[4], X[5], X[6], X[7]};
    row_not_finite |= row_probe(t, x, held, in.theta_c) != 0.0;
    metrics.row(t, X[3] - in.z1r, held, X[2], X[3], in.theta_c, in.kin.alpha, 0.0);
  }
  template <class Stepper>
  bool on_step(const Stepper& s) {
    if (has_pending) {
      regime = pending;
      has_pending = false;
    }
    const StateVector& X = s.x();
    const double v = std::sqrt(X[0] * X[0] + X[1] * X[1]);
    if (v < u.v_min || std::abs(X[2]) > u.omega_max || row_not_finite) return false;  // the scalar path tells why
    const double length = lane_length(plant), xs = plant.environment().x_s;
    double h_next = 0.0;
    if constexpr (!std::is_same_v<Stepper, Rk4>) h_next = s.h_next();
    if (vector_step(u, regime, exact_reach, crossing_in_vectors, X.data(), length, plant.vehicle().L, xs, h_next) &&
        s.t() < u.t_end) {
      handback = true;
      return false;
    }
    return true;
  }
  /// No event function can change sign within the next step: |g| >= |x0 - xs| - L/2, and the
  /// step moves x0 (dense output included) by at most `reach` (|vx| + |vy|) (reach_of). No
  /// further slack: where the vector steps end has no effect on a run's numbers (a step without a
  /// sign change is the same arithmetic on either path), and still_clear catches a step that
  /// breaks the bound anyway.
  /// On double (the driver) and on a vector (the RK4 group step's plan of the next step).
  template <class T>
  HSUV_INLINE static math::Mask<T> far(T vx, T vy, T x0, T L, T xs, double reach) {  // L: twice the reach
    const T margin = 0.5 * L + reach * (math::abs(vx) + math::abs(vy));
    return math::abs(T(x0 - xs)) > margin;
  }
  /// After a group step: the whole hull is still on its regime's side of the surface, so no event
  /// function changed sign. `far` makes this hold by a wide margin; the check turns a step that
  /// broke it anyway into a run on the scalar path instead of a missed event. `in_air`: the
  /// lane's regime is Air (else Submerged; with the attitude: heights_still_clear).
  template <class T>
  HSUV_INLINE static math::Mask<T> still_clear(math::Mask<T> in_air, T x0, T L, T xs) {
    return (in_air & (x0 > xs + 0.5 * L)) | (math::mask_not(in_air) & (x0 < xs - 0.5 * L));
  }
  static bool still_clear(Regime regime, double x0, double L, double xs) {
    return still_clear<double>(regime != Regime::Submerged, x0, L, xs);
  }
  /// `far` with the attitude, for the wetted-length model in still water (exact_reach): none of
  /// the three events (top end, CB, bottom end at the surface: g = h + half, h, h - half with
  /// h = x0 - xs and half = L |cos(theta)| / 2: physics::hull_half_extent) can change sign within the next
  /// step, by the same rule as `far`: |g'| <= |x0'| + (L / 2) |omega| <= |vx| + |vy| +
  /// (L / 2) |omega|, with fourfold room (reach). In water or air it holds wherever `far` does
  /// (half <= L / 2), and also for a tilted hull nearer the surface; in the crossing it is the
  /// test. `cos_theta`: math::cos of theta. L here: the hull's length.
  template <class T>
  HSUV_INLINE static math::Mask<T> heights_far(T vx, T vy, T omega, T x0, T cos_theta, T L, T xs, double reach) {
    const T h = x0 - xs, half = physics::hull_half_extent(L, cos_theta);
    const T margin = reach * (math::abs(vx) + math::abs(vy) + 0.5 * L * math::abs(omega));
    return (math::abs(T(h + half)) > margin) & (math::abs(h) > margin) & (math::abs(T(h - half)) > margin);
  }
  /// `still_clear` with the attitude (after a step that heights_far allowed): no event function
  /// changed sign. In water the top end is still below the surface, in air the bottom end above,
  /// in the crossing the top end above, the bottom end below and the CB on the side it started
  /// (`x0_start`).
  template <class T>
  HSUV_INLINE static math::Mask<T> heights_still_clear(math::Mask<T> in_water, math::Mask<T> in_air, T x0,
                                                       T x0_start, T cos_theta, T L, T xs) {
    const T h = x0 - xs, h_start = x0_start - xs, half = physics::hull_half_extent(L, cos_theta);
    const auto top_below = h + half < 0.0, bottom_above = h - half > 0.0;
    const auto cb_kept = ((h > 0.0) & (h_start > 0.0)) | ((h < 0.0) & (h_start < 0.0));
    const auto crossing = math::mask_not(in_water) & math::mask_not(in_air);
    return (in_water & top_below) | (in_air & bottom_above) |
           (crossing & math::mask_not(top_below) & math::mask_not(bottom_above) & cb_kept);
  }
  /// The one test of whether a lane's next step (RK4; DOPRI5 and DOP853: of at most h_next) can
  /// be a group step (the drivers', the one-lane system's handback; plan_next_step has its
  /// vector form). X: the body state's first five entries.
  static bool vector_step(const Uniform& u, Regime regime, bool exact_reach, bool crossing_in_vectors,
                          const double* X, double length, double hull_length, double xs, double h_next) {
    const double reach = reach_of(u, h_next);
    if (regime != Regime::Crossing && far(X[0], X[1], X[4], length, xs, reach)) return true;
    if (!exact_reach || (regime == Regime::Crossing && !crossing_in_vectors)) return false;
    return heights_far(X[0], X[1], X[2], X[4], math::cos(X[3]), hull_length, xs, reach);
  }
  /// The same after a step (or an adaptive trial) from x0_start to X.
  static bool still_clear_after(Regime regime, bool exact_reach, const double* X, double x0_start, double length,
                                double hull_length, double xs) {
    if (regime != Regime::Crossing && still_clear(regime, X[4], length, xs)) return true;
    return exact_reach && heights_still_clear<double>(regime == Regime::Submerged, regime == Regime::Air, X[4],
                                                      x0_start, math::cos(X[3]), hull_length, xs);
  }
  /// The reach of the next step: 4 h for the longest next step h, room for the speed to grow
  /// fourfold within the step. RK4: h = dt kRk4Stretch (a last step is stretched by at most
  /// that); its solution and dense output move x0 by h sum_i b_i(s) k_i with sum_i |b_i(s)| <= 1
  /// on [0, 1] (1 at s = 1), so by at most h max_i |x0'| at the stages, and |x0'| <= |vx| + |vy|.
  /// DOPRI5 and DOP853: h from the proposal h_next (plan_trial: capped by h_max, stretched by
  /// at most 1 %; a rejection only shortens it); the solution and either method's dense output
  /// move x0 by h times a mean of |x0'| over the step (the stages' states are not on the event
  /// functions' path, only the accepted end point is, and still_clear checks it).
  static double reach_of(const Uniform& u, double h_next) {
    return 4.0 * (u.adaptive ? 1.01 * std::min(h_next, u.so.h_max) : u.dt * detail::kRk4Stretch);
  }
};

/// Whether lane l's next step can be a group step (LaneSystem::vector_step; h_next: RK4 0).
template <class Law, int N>
bool vector_step(const Group<Law, N>& g, int l, double h_next) {
  const double X[5] = {g.X[0][l], g.X[1][l], g.X[2][l], g.X[3][l], g.X[4][l]};
  return LaneSystem<Law, N>::vector_step(g.u, g.regime[l], g.exact_reach[l] != 0.0, g.crossing_in_vectors[l], X,
                                         g.length[l], g.plant[l / VW].L[l % VW], g.surface[l], h_next);
}

/// Rk4::step's plan (detail::plan_step) on a lane's double or a vector of lanes: the step from
/// `remaining` before t_end lands on it if it is within dt kRk4Stretch, and is then that remainder.
template <class T>
HSUV_INLINE auto rk4_lands(const T& remaining, double dt) {
  return remaining <= dt * detail::kRk4Stretch;
}
template <class T>
HSUV_INLINE T rk4_step_size(const T& remaining, double dt) {
  return math::select(rk4_lands(remaining, dt), remaining, T(dt));
}

/// After an RK4 group step of the vector of lanes [l, l + VW): the driver's per-lane work as
/// vectors, with its operations (step_all): the new time, the checks of the end point, and the
/// next step's size and surface test. A lane that passes all needs no work of the driver; an
/// idle lane (the driver found no run for it) none either, and stays idle (h = 0).
/// `x0_start`: the CB heights at the step's start (for a lane in the crossing). Returns whether
/// some lane of the vector needs the driver.
template <class Law, int N>
HSUV_INLINE bool plan_next_step(Group<Law, N>& g, int l, const B& t, const B& h, const B& probe, const B& x0_start) {
  using Lane = LaneSystem<Law, N>;
  const Uniform& u = g.u;
  const B vx = B::load(&g.X[0][l]), vy = B::load(&g.X[1][l]), omega = B::load(&g.X[2][l]);
  const B cb_height = B::load(&g.X[4][l]), L = B::load(&g.length[l]), xs = B::load(&g.surface[l]);
  const B t_end(u.t_end);
  const auto lands = rk4_lands(B(t_end - t), u.dt);
  const B t1 = math::select(lands, t_end, B(t + h));
  t1.store(&g.t[l]);
  const auto idle = B::load(&g.active[l]) == 0.0;
  math::select(idle, B(0.0), rk4_step_size(B(t_end - t1), u.dt)).store(&g.h[l]);
  math::select(lands, B(1.0), B(0.0)).store(&g.lands[l]);
  const auto in_air = B::load(&g.in_air[l]) != 0.0;
  const double reach = Lane::reach_of(u, 0.0);
  auto on_side = Lane::still_clear(in_air, cb_height, L, xs);
  auto far = Lane::far(vx, vy, cb_height, L, xs, reach);
  const B crossing = B::load(&g.crossing[l]);
  const auto in_crossing = crossing != 0.0, exact = B::load(&g.exact_reach[l]) != 0.0;
  if (math::any(in_crossing | (exact & math::mask_not(far & on_side)))) {  // vector_step's tests with the attitude
    const auto fixed = math::mask_not(in_crossing);
    const B cos_theta = math::cos(B::load(&g.X[3][l])), hull = g.plant[l / VW].L;
    const auto near_side = Lane::heights_still_clear(fixed & math::mask_not(in_air), in_air, cb_height, x0_start,
                                                     cos_theta, hull, xs);
    const auto near_far = Lane::heights_far(vx, vy, omega, cb_height, cos_theta, hull, xs, reach);
    on_side = (fixed & (on_side | (exact & near_side))) | (in_crossing & near_side);
    far = (fixed & (far | (exact & near_far))) | (in_crossing & near_far);
  }
  const auto passed = (probe == 0.0) & math::mask_not(vx * vx + vy * vy < u.v_min * u.v_min) &
                      math::mask_not(math::abs(omega) > u.omega_max) & on_side;
  const auto clear = (passed & math::mask_not(lands) & far) | idle;
  math::select(passed, B(0.0), B(1.0)).store(&g.failed[l]);
  math::select(clear, B(0.0), B(1.0)).store(&g.attention[l]);
  math::select(clear, B(1.0), B(0.0)).store(&g.command_ready[l]);  // t1 = t + h: the last stage's time
  return math::any(math::mask_not(clear));
}

/// RK4 steps of every lane of the group, VW lanes per vector (Rk4::advance, lane by lane).
/// Returns whether some lane needs the driver (plan_next_step).
template <class Law, int N>
HSUV_CLONES bool step_group(Group<Law, N>& g) {
  constexpr int D = 8 + N;
  const Uniform& u = g.u;
  bool attention = false;
  for (int l = 0; l < W; l += VW) {
    const LaneCoefficientsT<B>& c = g.coefficients[l / VW];
    VectorSeas seas_of;
    const VectorSeas* seas = g.vector_seas(l, seas_of);
    const B crossing = B::load(&g.crossing[l]);
    const PlantCoefficientsT<B>* crossing_plant = math::any(crossing != 0.0) ? &g.plant[l / VW] : nullptr;
    // k1 + 2 k2 + 2 k3 + k4 summed as the stages come, in Rk4::advance's order (((k1 + 2 k2) +
    // 2 k3) + k4): the same bits, with two arrays of stages live instead of four.
    B x0[D], k[D], sum[D], x[D];
    for (int i = 0; i < D; ++i) x0[i] = B::load(&g.X[i][l]);
    const B t = B::load(&g.t[l]), h = B::load(&g.h[l]);
    // stage 1 at the accepted point, with the sample (held = clamp(delta_cmd)) and the log row
    B held = B::load(&g.held[l]);
    // the command at t: the last stage's of the previous group step, if every lane has it
    const bool command_ready = !math::any(B::load(&g.command_ready[l]) == 0.0);
    B theta_c = command_ready ? B::load(&g.theta_c_next[l]) : B(0.0), theta_c_mid, alpha;
    evaluate<Law, N, true>(u, c, seas, t, x0, true, held, sum, theta_c, command_ready, crossing_plant, crossing,
                     &alpha);  // k1, the sum's start
    held.store(&g.held[l]);
    const B row_values[8] = {x0[0] * x0[0] + x0[1] * x0[1], x0[1], x0[2], x0[3], x0[4], x0[5], x0[6], x0[7]};
    B probe = row_probe(t, row_values, held, theta_c);
    g.metrics[l / VW].row(t, x0[3] - x0[6], held, x0[2], x0[3], theta_c, alpha, B(0.0));
    for (int s = 1; s < 4; ++s) {
      const B step = s == 3 ? h : 0.5 * h;  // t0 + 0.5 h, t0 + h: the stage times of Rk4
      const B ts = t + step;
      const B* k_previous = s == 1 ? sum : k;
      for (int i = 0; i < D; ++i) x[i] = x0[i] + step * k_previous[i];
      B hs = held;
      // stages 2 and 3 are both at t0 + h/2: one command for the two
      evaluate<Law, N, true>(u, c, seas, ts, x, false, hs, k, s == 3 ? theta_c : theta_c_mid, s == 2, crossing_plant,
                       crossing);
      for (int i = 0; i < D; ++i) sum[i] = s == 3 ? sum[i] + k[i] : sum[i] + 2.0 * k[i];
    }
    const B h6 = h / 6.0;
    for (int i = 0; i < D; ++i) {
      const B x1 = x0[i] + h6 * sum[i];
      x1.store(&g.X[i][l]);
      probe += x1 * 0.0;  // x * 0 is NaN exactly for a non-finite x
    }
    probe.store(&g.probe[l]);
    theta_c.store(&g.theta_c_next[l]);  // the last stage's, at t + h
    attention = plan_next_step(g, l, t, h, probe, x0[4]) || attention;
  }
  return attention;
}

/// A row of DOP853's tableau (dop853::a[I]; I = 12: the weights b) or its 5th-order error
/// weights, as a compile-time function of the stage.
template <int I>
struct Dop853Row {
  static constexpr double at(std::size_t j) { return dop853::a[I][j]; }
};
struct Dop853ErrorRow {
  static constexpr double at(std::size_t j) { return dop853::e5[j]; }
};

/// sum_j Row::at(j) k[j][i] from 0.0 over the stages of the sequence, left to right, zero
/// weights skipped: Dop853's `weighted`, term by term.
template <class Row, class K, std::size_t... J>
HSUV_INLINE B dop853_weighted(const K& k, int i, std::index_sequence<J...>) {
  B acc(0.0);
  ((Row::at(J) != 0.0 ? (void)(acc += Row::at(J) * k[J][i]) : (void)0), ...);
  return acc;
}

/// One trial of every lane of the group with the lane's own step h (0 for an idle lane), VW
/// lanes per vector, by method M (Dopri5 or Dop853): M::advance, M's FSAL stage and
/// M::error_norm term by term in their order, so a lane's numbers are the scalar stepper's.
/// Before the stages, `fresh` lanes get their first stage f(t, x) (with the sample) and
/// `row_due` lanes their log row (masked: a lane retrying a rejected trial has neither). Out:
/// Y1 = y1, K_next = f(t_next, y1), err, and the law's elevator and command at (t_next, y1)
/// (the next row's, with continuous control). DOPRI5's 7th stage is f(t + h, y1) and enters
/// its error; DOP853 evaluates f(t_next, y1) after its 12 stages, outside the error (the
/// scalar stepper only for an accepted trial: the caller reads it only then).
template <class M, class Law, int N>
HSUV_CLONES void step_group_adaptive(Group<Law, N>& g) {
  constexpr int D = 8 + N;
  constexpr bool dopri5 = std::is_same_v<M, Dopri5>;
  static_assert(dopri5 || std::is_same_v<M, Dop853>, "the adaptive lanes run DOPRI5 or DOP853");
  constexpr int S = dopri5 ? 7 : 13;  // stages kept: the last is f(t_next, y1)
  using math::select;
  const Uniform& u = g.u;
  const bool sample = u.continuous;  // else the input is held over the step (the sample at t)
  const PlantCoefficientsT<B>* no_crossing = nullptr;  // a lane in the crossing is the one-lane system's
  for (int l = 0; l < W; l += VW) {
    const LaneCoefficientsT<B>& c = g.coefficients[l / VW];
    VectorSeas seas_of;
    const VectorSeas* seas = g.vector_seas(l, seas_of);
    B y0[D], k[S][D], x[D];
    for (int i = 0; i < D; ++i) y0[i] = B::load(&g.X[i][l]);
    const B t = B::load(&g.t[l]), h = B::load(&g.h[l]);
    B held = B::load(&g.held[l]), theta_c = B::load(&g.theta_c[l]);
    const auto fresh = B::load(&g.fresh[l]) != 0.0, row = B::load(&g.row_due[l]) != 0.0;
    B probe(0.0), fsal_probe(0.0);
    if (math::any(fresh)) {
      B held_f = held, theta_f;
      evaluate<Law, N, false>(u, c, seas, t, y0, true, held_f, k[0], theta_f, false, no_crossing, B(0.0));
      for (int i = 0; i < D; ++i) k[0][i] = select(fresh, k[0][i], B::load(&g.K0[i][l]));
      held = select(fresh, held_f, held);
      theta_c = select(fresh, theta_f, theta_c);
      held.store(&g.held[l]);
      theta_c.store(&g.theta_c[l]);
    } else {
      for (int i = 0; i < D; ++i) k[0][i] = B::load(&g.K0[i][l]);
    }
    for (int i = 0; i < D; ++i) k[0][i].store(&g.K0[i][l]);
    if (math::any(row)) {
      const B row_values[8] = {y0[0] * y0[0] + y0[1] * y0[1], y0[1], y0[2], y0[3], y0[4], y0[5], y0[6], y0[7]};
      probe = select(row, row_probe(t, row_values, held, theta_c), B(0.0));
      MetricsAccumulatorT<B>& m = g.metrics[l / VW];
      const MetricsAccumulatorT<B> before = m;
      m.row(t, y0[3] - y0[6], held, y0[2], y0[3], theta_c, -math::atan2(y0[1], y0[0]), B(0.0));  // KinematicsT's alpha
      if (math::any(math::mask_not(row)))
        MetricsAccumulatorT<B>::for_each_field_of([&](B& now, const B& old) HSUV_LAMBDA { now = select(row, now, old); },
                                                  m, before);
    }
    B theta_s;
    auto stage = [&](int s, const B& ts, bool same_time) HSUV_LAMBDA {
      B hs = held;
      evaluate<Law, N, false>(u, c, seas, ts, x, sample, hs, k[s], theta_s, same_time, no_crossing, B(0.0));
      return hs;
    };
    B held_next;
    if constexpr (dopri5) {
      // Stages 2..7 (Dopri5::advance, term by term), stages 6 and 7 at t + h. A loop over the
      // stages, not unrolled: one copy of the closed loop's right-hand side serves the six.
      const B t1 = t + h;
      for (int s = 1; s <= 6; ++s) {
        B ts = t1;
        switch (s) {
          case 1:
            for (int i = 0; i < D; ++i) x[i] = y0[i] + (h * M::a21) * k[0][i];
            ts = t + M::c2 * h;
            break;
          case 2:
            for (int i = 0; i < D; ++i) x[i] = y0[i] + h * (M::a31 * k[0][i] + M::a32 * k[1][i]);
            ts = t + M::c3 * h;
            break;
          case 3:
            for (int i = 0; i < D; ++i) x[i] = y0[i] + h * (M::a41 * k[0][i] + M::a42 * k[1][i] + M::a43 * k[2][i]);
            ts = t + M::c4 * h;
            break;
          case 4:
            for (int i = 0; i < D; ++i)
              x[i] = y0[i] + h * (M::a51 * k[0][i] + M::a52 * k[1][i] + M::a53 * k[2][i] + M::a54 * k[3][i]);
            ts = t + M::c5 * h;
            break;
          case 5:
            for (int i = 0; i < D; ++i)
              x[i] = y0[i] + h * (M::a61 * k[0][i] + M::a62 * k[1][i] + M::a63 * k[2][i] + M::a64 * k[3][i] +
                                  M::a65 * k[4][i]);
            break;
          default:
            for (int i = 0; i < D; ++i)
              x[i] = y0[i] + h * (M::a71 * k[0][i] + M::a73 * k[2][i] + M::a74 * k[3][i] + M::a75 * k[4][i] +
                                  M::a76 * k[5][i]);
            break;
        }
        // the 7th stage is FSAL, f(t + h, y1), at the time of stage 6 (its command shared)
        const B held_s = stage(s, ts, s == 6);
        if (s == 6) held_next = held_s;
      }
      // Dopri5::error_norm
      B sum(0.0);
      for (int i = 0; i < D; ++i) {
        const B e = h * (M::e1 * k[0][i] + M::e3 * k[2][i] + M::e4 * k[3][i] + M::e5 * k[4][i] + M::e6 * k[5][i] +
                         M::e7 * k[6][i]);
        const B sc = u.so.atol + u.so.rtol * math::max(math::abs(y0[i]), math::abs(x[i]));
        const B r = e / sc;
        sum += r * r;
      }
      math::sqrt(sum / static_cast<double>(D)).store(&g.err[l]);
    } else {
      // Stages 1..11 (Dop853::advance, stage_point): y0 + h sum_j a_ij k_j from 0.0, left to
      // right, zero weights skipped (Dop853's `weighted`), stage 11 at t + h. A loop, not
      // unrolled: one copy of the closed loop's right-hand side serves the eleven stages.
      for (int s = 1; s <= 11; ++s) {
        for (int i = 0; i < D; ++i) {
          B acc(0.0);
          for (int j = 0; j < s; ++j)
            if (dop853::a[s][j] != 0.0) acc += dop853::a[s][j] * k[j][i];
          x[i] = y0[i] + h * acc;
        }
        stage(s, s == 11 ? B(t + h) : B(t + dop853::c[s] * h), false);
      }
      // y1 = y0 + h sum b_i k_i, and Dop853::error_norm with that increment.
      B err5(0.0), err3(0.0);
      for (int i = 0; i < D; ++i) {
        const B increment = dop853_weighted<Dop853Row<12>>(k, i, std::make_index_sequence<12>{});
        x[i] = y0[i] + h * increment;
        const B sc = u.so.atol + u.so.rtol * math::max(math::abs(y0[i]), math::abs(x[i]));
        const B e3 = increment - dop853::bhh[0] * k[0][i] - dop853::bhh[1] * k[8][i] - dop853::bhh[2] * k[11][i];
        const B e5 = dop853_weighted<Dop853ErrorRow>(k, i, std::make_index_sequence<12>{});
        err3 += (e3 / sc) * (e3 / sc);
        err5 += (e5 / sc) * (e5 / sc);
      }
      B denominator = err5 + 0.01 * err3;
      denominator = select(denominator <= 0.0, B(1.0), denominator);
      (math::abs(h) * err5 * math::sqrt(1.0 / (static_cast<double>(D) * denominator))).store(&g.err[l]);
      held_next = stage(12, B::load(&g.t_next[l]), false);  // FSAL (Dop853::complete_trial): f(t_next, y1)
    }
    held_next.store(&g.held_next[l]);
    theta_s.store(&g.theta_c_next[l]);
    for (int i = 0; i < D; ++i) {
      x[i].store(&g.Y1[i][l]);
      k[S - 1][i].store(&g.K_next[i][l]);
      probe += x[i] * 0.0;
      fsal_probe += k[S - 1][i] * 0.0;
    }
    probe.store(&g.probe[l]);
    fsal_probe.store(&g.fsal_probe[l]);
  }
}

// ------------------------------------------------------------------------------------------------
// The driver

/// The group's main loop: refill lanes, route lanes near the surface through the one-lane
/// system, step the rest together; until no run is left (or the interrupt is requested).
template <class Law, int N, class Fill, class Surface, class FinalRow, class ScalarLane>
void step_all(Group<Law, N>& g, Fill& fill, Surface& surface, FinalRow& final_row, ScalarLane& scalar_lane,
              Interrupt* interrupt) {
  // Most group steps leave every lane planned (no attention): the driver then only counts them.
  bool attention = true;
  int n_active = 0;
  for (unsigned iteration = 0;; ++iteration) {
    if (interrupt != nullptr && iteration % 16 == 0 && interrupt->check()) return;
    if (attention) {
      n_active = 0;
      for (int l = 0; l < W; ++l) {
        if (g.attention[l] != 0.0) {  // else the group step has planned the lane's next step
          g.command_ready[l] = 0.0;
          if (!g.active[l]) fill(l);
          // a lane whose next step may meet an event goes through the one-lane system
          while (g.active[l] && !vector_step(g, l, 0.0)) {
            surface(l);
            if (!g.active[l]) fill(l);
          }
          if (g.active[l]) {
            g.h[l] = rk4_step_size(g.u.t_end - g.t[l], g.u.dt);
            g.attention[l] = 0.0;
          } else {
            g.h[l] = 0.0;
          }
        }
        n_active += g.active[l] ? 1 : 0;
      }
    }
    if (n_active == 0) break;
    attention = step_group<Law, N>(g);  // and plan_next_step
    for (int l = 0; l < W; ++l) g.steps[l] += g.active[l] ? 1 : 0;
    for (int l = 0; attention && l < W; ++l) {
      if (!g.active[l] || g.attention[l] == 0.0) continue;
      if (g.failed[l] != 0.0) {
        scalar_lane(l);
        continue;
      }
      if (g.lands[l] != 0.0) final_row(l);
    }
  }
}
/// The main loop of DOPRI5 and DOP853 lanes (M): as step_all, with each lane's own step size.
/// A lane at an accepted point near the surface (or at its run's start: the automatic first
/// step) goes through the one-lane system; the others take one trial together
/// (step_group_adaptive), then each lane accepts or rejects its trial with the scalar
/// stepper's controller (M::plan_trial, M::proposal: M's own constants). Whatever the scalar
/// stepper would have to retry (a non-finite trial or FSAL stage, a step below h_min, a stall,
/// max_steps) hands the run to the scalar path.
template <class M, class Law, int N, class Fill, class Surface, class FinalRow, class ScalarLane>
void step_all_adaptive(Group<Law, N>& g, Fill& fill, Surface& surface, FinalRow& final_row,
                       ScalarLane& scalar_lane, Interrupt* interrupt) {
  const Uniform& u = g.u;
  for (unsigned iteration = 0;; ++iteration) {
    if (interrupt != nullptr && iteration % 16 == 0 && interrupt->check()) return;
    int n_active = 0;
    for (int l = 0; l < W; ++l) {
      if (!g.active[l]) fill(l);
      while (g.active[l] && g.row_due[l] != 0.0 &&
             (g.control[l].h_next == 0.0 || !vector_step(g, l, g.control[l].h_next))) {
        surface(l);
        if (!g.active[l]) fill(l);
      }
      g.h[l] = 0.0;
      if (!g.active[l]) continue;
      g.trial[l] = M::plan_trial(g.t[l], u.t_end, g.control[l].h_next, u.so);
      if (g.steps[l] >= u.so.max_steps || g.trial[l].too_small) {
        scalar_lane(l);
        --l;  // the lane takes the next run
        continue;
      }
      g.h[l] = g.trial[l].plan.h;
      g.t_next[l] = g.trial[l].plan.lands ? u.t_end : g.t[l] + g.h[l];
      ++n_active;
    }
    if (n_active == 0) break;  // no lane could be filled: no run is left
    step_group_adaptive<M, Law, N>(g);
    for (int l = 0; l < W; ++l) {
      if (!g.active[l] || g.h[l] == 0.0) continue;
      g.fresh[l] = g.row_due[l] = 0.0;
      const double err = g.err[l];
      const double y1[5] = {g.Y1[0][l], g.Y1[1][l], g.Y1[2][l], g.Y1[3][l], g.Y1[4][l]};
      if (!(g.probe[l] == 0.0) || !std::isfinite(err) ||
          !LaneSystem<Law, N>::still_clear_after(g.regime[l], g.exact_reach[l] != 0.0, y1, g.X[4][l], g.length[l],
                                                 g.plant[l / VW].L[l % VW], g.surface[l])) {
        scalar_lane(l);  // a non-finite row, or a trial the scalar stepper would retry
        continue;
      }
      const detail::Trial& trial = g.trial[l];
      detail::StepControl& control = g.control[l];
      const double h_new = M::proposal(err, control.err_old, trial, g.last_rejected[l]);
      if (!(err <= 1.0)) {  // rejected: the same first stage, a shorter step
        control.h_next = h_new;
        g.last_rejected[l] = true;
        continue;
      }
      if (!(g.fsal_probe[l] == 0.0)) {  // the FSAL stage of an accepted trial (DOP853's is outside err)
        scalar_lane(l);  // the scalar stepper would retry the trial
        continue;
      }
      control.err_old = M::next_err_old(err);
      g.last_rejected[l] = false;
      g.t[l] = g.t_next[l];
      for (int i = 0; i < 8 + N; ++i) {
        g.X[i][l] = g.Y1[i][l];
        g.K0[i][l] = g.K_next[i][l];
      }
      if (u.continuous) {  // FSAL: the first stage of the next step and its row's values
        g.held[l] = g.held_next[l];
        g.theta_c[l] = g.theta_c_next[l];
      } else {
        g.fresh[l] = 1.0;  // a new sample
      }
      g.row_due[l] = 1.0;
      ++g.steps[l];
      control.h_next = h_new;
      if (!trial.plan.lands && u.so.stall_steps > 0) {
        control.n_small_steps = M::is_small_step(trial.plan.h, g.t[l], u.t_end, u.so) ? control.n_small_steps + 1 : 0;
        if (control.n_small_steps >= u.so.stall_steps) {
          scalar_lane(l);
          continue;
        }
      }
      const double v2 = g.X[0][l] * g.X[0][l] + g.X[1][l] * g.X[1][l];
      if (v2 < u.v_min * u.v_min || std::abs(g.X[2][l]) > u.omega_max) {
        scalar_lane(l);
        continue;
      }
      if (trial.plan.lands) final_row(l);
    }
  }
}

template <class Stepper, class Law, int N>
void run_lanes(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
               const RunFailed& failed, Interrupt* interrupt) {
  constexpr int D = 8 + N;
  Uniform u = make_uniform(K.base, {}, K.settle_band);
  u.perturbation_structured = K.perturbation_structured;
  u.perturbation_moment = K.perturbation_moment;
  auto g_ptr = std::make_unique<Group<Law, N>>(u);
  Group<Law, N>& g = *g_ptr;
  bool exhausted = false;

  auto release = [&](int l) {
    const long id = g.run_id[l];
    g.active[l] = 0.0;
    g.run_id[l] = -1;
    g.h[l] = 0.0;
    g.sea[l] = nullptr;
    return id;
  };
  auto scalar_lane = [&](int l) {  // the run did not reach t_end in the kernel: the scalar path's answer
    const long id = release(l);
    try {
      done(id, run_scalar(g.run[l].config, K.settle_band, interrupt));
    } catch (const std::exception& e) {
      failed(id, e);
    }
  };
  auto final_row = [&](int l) {  // append_final: the sample and row at t_end, then the metrics
    LaneSystem<Law, N> sys(g.u, g, l);
    StateVector X(D);
    for (int i = 0; i < D; ++i) X[i] = g.X[i][l];
    sys.sample_and_row(g.t[l], X);
    if (sys.row_not_finite) {
      scalar_lane(l);
      return;
    }
    const Vector6 pub = Model::to_public(X.head<6>());
    LaneRunResult r;
    r.metrics = sys.metrics.finish(0, g.t[l], pub);
    r.n_steps = g.steps[l];
    r.n_one_lane_steps = g.one_lane_steps[l];
    done(release(l), r);
  };
  auto fill = [&](int l) {
    while (!exhausted) {
      const long id = next();
      if (id < 0) {
        exhausted = true;
        return;
      }
      try {
        Run& run = g.run[l];
        ScenarioConfig& c = run.config;
        c = K.base;
        build(id, c);
        run.controller = make_controller(c);  // validates the gains
        if (!lanes_config_reason(c).empty() || !c.x0.allFinite() || !(c.x0[0] > c.options.v_min)) {
          done(id, run_scalar(c, K.settle_band, interrupt));  // throws for an invalid x0, as the scalar path
          continue;
        }
        run.plant = std::make_unique<Model>(c.plant_vehicle, c.environment, c.model);
        g.length[l] = lane_length(*run.plant);
        g.surface[l] = c.environment.x_s;
        g.sea[l] = run.plant->sea().active() ? &run.plant->sea() : nullptr;
        run.perturbation = perturbation_coefficients(c.perturbation);
        run.perturbed = c.perturbation.active();
        run.structured = c.perturbation.structured();
        pack(g.plant[l / VW], l % VW, run.plant->coefficients());
        g.exact_reach[l] = !run.plant->sea().active() && c.model.exit_model == ExitModel::WettedLength ? 1.0 : 0.0;
        g.crossing_in_vectors[l] = g.exact_reach[l] != 0.0 && crossing_in_vectors(g.u, c, *run.plant, *run.controller);
        run.metrics.delta_max = c.plant_vehicle.delta_max;
        run.metrics.settle_band = K.settle_band;
        run.metrics.settle_after = c.verdict.settle_after;
        const Vector6 xb = Model::to_body(c.x0);
        for (int i = 0; i < 6; ++i) g.X[i][l] = xb[i];
        g.X[6][l] = c.x0[3];
        g.X[7][l] = c.x0[2];
        double xc[kMaxStateDim] = {};
        run.controller->initial_states(xc);
        for (int j = 0; j < D - 8; ++j) g.X[8 + j][l] = xc[j];
        g.t[l] = 0.0;
        g.h[l] = 0.0;
        g.held[l] = 0.0;
        g.set_regime(l, run.plant->regime_at(0.0, xb.data()));
        g.steps[l] = g.one_lane_steps[l] = 0;
        g.control[l] = detail::StepControl{};  // h_next 0: the first step is the one-lane system's
        g.last_rejected[l] = false;
        g.fresh[l] = g.row_due[l] = 1.0;
        g.set_lane_metrics(l, MetricsAccumulator(run.metrics));
        g.run_id[l] = id;
        g.active[l] = 1.0;
        return;
      } catch (const std::exception& e) {
        failed(id, e);
      }
    }
  };
  auto surface = [&](int l) {  // integrate the lane through the surface on the one-lane system
    LaneSystem<Law, N> sys(g.u, g, l);
    StateVector X0(D);
    for (int i = 0; i < D; ++i) X0[i] = g.X[i][l];
    Stepper stepper;
    IntegrationResult r;
    if constexpr (std::is_same_v<Stepper, Rk4>) {
      r = integrate(stepper, sys, g.t[l], X0, g.u.t_end, g.u.so);
    } else {
      // The run goes on as one integration: its step count so far, its interval (the stall
      // floor) and the step-size control of its last accepted step carry over.
      StepperOptions so = g.u.so;
      so.max_steps = std::max(1L, so.max_steps - g.steps[l]);
      Integration<Stepper, LaneSystem<Law, N>> integration(stepper, sys, so);
      integration.start(g.t[l], X0, g.u.t_end);
      stepper.set_interval(0.0, g.u.t_end);
      if (g.control[l].h_next > 0.0) stepper.resume_step_control(g.control[l]);
      integration.advance(kInf);
      r = integration.take_result();
      g.control[l] = stepper.step_control();
      g.last_rejected[l] = false;
      g.fresh[l] = g.row_due[l] = 1.0;
    }
    g.steps[l] += r.n_steps;
    g.one_lane_steps[l] += r.n_steps;
    g.set_lane_metrics(l, sys.metrics);
    g.held[l] = sys.held;
    for (int i = 0; i < D; ++i) g.X[i][l] = stepper.x()[i];
    g.t[l] = stepper.t();
    g.set_regime(l, sys.regime);
    if (sys.handback) return;
    if (r.status == IntegrationStatus::Success) {
      final_row(l);
    } else {
      scalar_lane(l);
    }
  };

  // Any exception that escapes a lane's own handling: the runs in flight become failed rows
  // (never std::terminate in a worker), then it propagates to the caller.
  auto fail_in_flight = [&](const std::exception_ptr& error) noexcept {
    for (int l = 0; l < W; ++l) {
      if (!g.active[l]) continue;
      g.active[l] = 0.0;
      try {
        try {
          std::rethrow_exception(error);
        } catch (const std::exception& e) {
          failed(g.run_id[l], e);
        } catch (...) {
          failed(g.run_id[l], std::runtime_error("unknown exception"));
        }
      } catch (...) {  // `failed` itself could not record it (out of memory): the row stays failed
      }
    }
  };
  try {
    if constexpr (std::is_same_v<Stepper, Rk4>) {
      step_all(g, fill, surface, final_row, scalar_lane, interrupt);
    } else {
      step_all_adaptive<Stepper>(g, fill, surface, final_row, scalar_lane, interrupt);
    }
  } catch (...) {
    fail_in_flight(std::current_exception());
    throw;
  }
}

/// The batch with `Stepper`, for the scenario's law (each law and state count its own instance).
template <class Stepper>
void run_method(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
                const RunFailed& failed, Interrupt* interrupt) {
  const std::shared_ptr<const Controller> ctrl = make_controller(K.base);
  visit_law(*ctrl, [&](const auto& law) {
    using Law = std::decay_t<decltype(law)>;
    if constexpr (kTemplatedLaw<Law>) {
      Law::with_state_count(law.num_states(), [&](auto states) {
        run_lanes<Stepper, Law, decltype(states)::value>(K, next, build, done, failed, interrupt);
      });
    }
  });
}

}  // namespace

}  // namespace hsuv
