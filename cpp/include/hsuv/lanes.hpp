// The lanes kernel: closed-loop RK4, DOPRI5 and DOP853 runs vectorised across runs.
//
// 16 runs ("lanes") of one scenario are advanced together in structure-of-arrays form; each lane
// has its own time and step (after a surface event its grid restarts at the event time, as in
// the scalar path) and refills itself with the next run when its run ends. With DOPRI5 or DOP853
// each lane has its own step size: the lanes take one trial step together, then each accepts or
// rejects its own with the scalar stepper's controller (plan_trial, proposal of the method), a
// rejected lane retrying with its first stage kept while the others go on. Far from the surface
// no event is possible (a rigorous bound on the step's motion) and a step is pure SIMD
// arithmetic: the Batch instance of the templated plant, laws and metrics (plant.hpp, laws.hpp,
// metrics.hpp). A lane whose next step could reach the surface is advanced by the integrator's
// own driver (integrators.hpp: events, exact re-steps) on the double Model and controller, so
// event handling is the scalar path's. The math functions are the same in every instance
// (scalar.hpp) and the core is compiled with -ffp-contract=off: a run's numbers are the scalar
// engine's bit for bit, and never depend on its lane, group, chunk or thread.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "hsuv/scenario.hpp"

namespace hsuv {

/// Empty if runs of `base` with per-run parameters `names` can use the lanes kernel, else why not.
/// Per-run values that make one run non-vectorisable (e.g. a sampled actuator_tau > 0) are not
/// a reason: such runs go through the scalar path inside the kernel.
std::string lanes_unsupported_reason(const ScenarioConfig& base, const std::vector<std::string>& names);

/// Empty if this one config can run on the lanes kernel, else why not.
std::string lanes_config_reason(const ScenarioConfig& config);

/// What a run of the kernel produces (the batch needs only metrics).
struct LaneRunResult {
  Metrics metrics;
  std::string message;      ///< "" = reached t_end
  bool scalar = false;      ///< true: the run was (re)done by the scalar path (it did not reach t_end in the kernel, or its config is not vectorisable)
  long n_steps = 0;         ///< accepted steps in the kernel (0 for a scalar run)
  long n_one_lane_steps = 0;  ///< of n_steps, those of the one-lane system (near the surface's events)
};

class LanesKernel {
 public:
  static constexpr int kLanes = 16;
  /// Throws std::invalid_argument(lanes_unsupported_reason(base, names)) if not vectorisable.
  LanesKernel(const ScenarioConfig& base, const std::vector<std::string>& names, double settle_band);

  /// Runs until `next()` returns a negative index: `build(i, c)` fills run i's config (copy of the
  /// base with its parameters, validated; may throw: the exception is passed to `failed`), `done`
  /// receives each finished run. One call = one thread (16 lanes); call from several threads with
  /// a shared `next` for a parallel batch. Results never depend on the scheduling.
  /// An exception that escapes the group (e.g. std::bad_alloc outside a run's own try, or thrown
  /// by `done`) first hands each run in flight to `failed`, then propagates. With an
  /// `interrupt`, the group stops (runs in flight are dropped unreported) once it is requested.
  void run(const std::function<long()>& next, const std::function<void(long, ScenarioConfig&)>& build,
           const std::function<void(long, const LaneRunResult&)>& done,
           const std::function<void(long, const std::exception&)>& failed,
           Interrupt* interrupt = nullptr) const;

  /// One run through the same kernel (lane 0 of a group of one): equals its row in any batch.
  LaneRunResult run_one(const ScenarioConfig& config) const;

 private:
  ScenarioConfig base_;
  double settle_band_;
  bool perturb_structured_, perturb_moment_;
};

}  // namespace hsuv
