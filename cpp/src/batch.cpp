#include "hsuv/batch.hpp"

#include "hsuv/lanes.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace hsuv {

// Which scenarios the lanes kernel runs (the engine choice of run_batch; lanes.hpp).
std::string lanes_config_reason(const ScenarioConfig& c) {
  const SimulationOptions& o = c.options;
  const bool rk4 = o.integrator == IntegratorKind::Rk4;
  if (o.control_period > 0.0) return "a control_period is set (the lanes kernel samples the control at every step)";
  if (rk4 && o.continuous_control())
    return "control_hold is continuous (the lanes kernel's RK4 holds the control over each step)";
  if (!o.t_eval.empty()) return "t_eval is set (the lanes kernel streams metrics, no output grid)";
  if (c.model.yc_inertia) return "model.yc_inertia is on";
  bool templated = false;
  std::string kind = "open_loop", templated_names;
  for_each_law([&](const auto& law) {
    using Law = typename std::decay_t<decltype(law)>::law_type;
    if (law.kind == c.controller.kind) kind = Law::kName;
    if constexpr (kTemplatedLaw<Law>) {
      templated = templated || law.kind == c.controller.kind;
      templated_names += std::string(templated_names.empty() ? "" : ", ") + Law::kName;
    }
  });
  if (!templated) return "the controller is " + kind + " (the lanes kernel runs " + templated_names + ")";
  if (!c.command.closed_form()) return "the command is a table or a function (the lanes kernel runs sine, step, smooth_step)";
  const Perturbation& p = c.perturbation;
  if (p.delta_f3_fn || p.delta_g3_fn || p.moment_fn) return "the perturbation has a function of time";
  if (c.plant_vehicle.thrust.kind == Thrust::Kind::Table || c.vehicle.thrust.kind == Thrust::Kind::Table)
    return "the thrust is a table";
  if (c.plant_vehicle.thrust.kind != c.vehicle.thrust.kind) return "plant and controller thrust kinds differ";
  if (c.plant_vehicle.actuator_tau > 0.0) return "the actuator has a lag (actuator_tau > 0)";
  if (std::isfinite(c.plant_vehicle.delta_rate_max)) return "the actuator has a rate limit (delta_rate_max)";
  if (rk4 && o.t_end / o.dt + 64.0 > static_cast<double>(o.max_steps)) return "max_steps may be reached";
  return "";
}

std::string lanes_unsupported_reason(const ScenarioConfig& base, const std::vector<std::string>& names) {
  (void)names;  // per-run values are checked per run (non-vectorisable runs go to the scalar path)
  return lanes_config_reason(base);
}


namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Writes the log's columns `cols` at the grid times into `out` (n_grid x cols.size(), row-major):
/// linear interpolation between the rows around each time; at an event the log has two rows at
/// the same time (before and after a jump) and the later one is used. NaN after the last row.
void interpolate_onto_grid(const RowMatrix& log, const std::vector<double>& grid, const std::vector<int>& cols,
                           double* out) {
  const Eigen::Index n = log.rows();
  const std::size_t nc = cols.size();
  Eigen::Index r = 0;  // last row with t <= grid[k] (grid is increasing: one sweep)
  for (std::size_t k = 0; k < grid.size(); ++k) {
    double* o = out + k * nc;
    const double tg = grid[k];
    if (n == 0 || tg < log(0, column::t)) {
      std::fill(o, o + nc, kNaN);
      continue;
    }
    while (r + 1 < n && log(r + 1, column::t) <= tg) ++r;
    const double t0 = log(r, column::t);
    if (r + 1 >= n) {
      for (std::size_t c = 0; c < nc; ++c) o[c] = tg == t0 ? log(r, cols[c]) : kNaN;
      continue;
    }
    const double t1 = log(r + 1, column::t);
    const double w = (tg - t0) / (t1 - t0);  // t1 > tg >= t0
    for (std::size_t c = 0; c < nc; ++c) {
      const double a = log(r, cols[c]), b = log(r + 1, cols[c]);
      o[c] = w == 0.0 ? a : a + w * (b - a);
    }
  }
}

void count_row(const BatchOptions& options) {
  if (options.rows_done != nullptr) options.rows_done->fetch_add(1, std::memory_order_relaxed);
}

void set_verdict(BatchResult& res, std::size_t i, Verdict v) {
  res.verdict[i] = v.kind;
  res.verdict_reason[i] = std::move(v.reason);
}

/// Records the first exception that escaped a worker (a worker never lets one out: that would
/// be std::terminate). Never throws: under memory exhaustion the message may stay empty.
class WorkerErrors {
 public:
  void record(std::exception_ptr error) noexcept {
    std::lock_guard<std::mutex> lock(mutex_);
    if (has_error_) return;
    has_error_ = true;
    try {
      std::rethrow_exception(error);
    } catch (const std::exception& e) {
      try {
        what_ = e.what();
      } catch (...) {
      }
    } catch (...) {
      try {
        what_ = "unknown exception";
      } catch (...) {
      }
    }
  }
  bool any() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return has_error_;
  }
  std::string what() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return what_;
  }

 private:
  mutable std::mutex mutex_;
  bool has_error_ = false;
  std::string what_;
};

/// Runs `worker` on n_threads threads (or on this thread for one) and waits for them. The
/// calling thread, which owns `interrupt`, polls it while it waits (every 20 ms), so an
/// interruption requested there (Ctrl-C in Python) reaches the workers, which test the flag.
/// If no thread can be started the caller runs the worker itself.
template <class Worker>
void run_on_threads(int n_threads, Interrupt* interrupt, Worker&& worker) {
  if (n_threads <= 1) {
    worker();
    return;
  }
  std::mutex mutex;
  std::condition_variable all_done;
  int running = 0;
  auto body = [&]() {
    worker();
    std::lock_guard<std::mutex> lock(mutex);
    if (--running == 0) all_done.notify_all();
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(n_threads));
  for (int t = 0; t < n_threads; ++t) {
    try {
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++running;
      }
      pool.emplace_back(body);
    } catch (...) {  // could not start a thread: the started ones do all runs
      std::lock_guard<std::mutex> lock(mutex);
      --running;
      break;
    }
  }
  if (pool.empty()) {
    worker();
    return;
  }
  {
    std::unique_lock<std::mutex> lock(mutex);
    while (running > 0) {
      all_done.wait_for(lock, std::chrono::milliseconds(20));
      if (interrupt != nullptr) {
        lock.unlock();
        interrupt->check();
        lock.lock();
      }
    }
  }
  for (auto& th : pool) th.join();
}

/// Rows no run has written (their status is still kBatchRunFailed with no message): an
/// interruption or a worker that stopped on an exception (e.g. memory exhaustion) left them.
void mark_unfinished_rows(BatchResult& res, bool interrupted, const WorkerErrors& errors) {
  const std::string why = interrupted ? std::string("interrupted before the run finished")
                                      : "not run: a worker stopped on " +
                                            (errors.what().empty() ? std::string("an exception") : errors.what());
  for (std::size_t i = 0; i < res.status.size(); ++i) {
    if (res.status[i] != kBatchRunFailed || !res.messages[i].empty()) continue;
    res.status[i] = interrupted ? static_cast<int>(IntegrationStatus::Interrupted) : kBatchRunFailed;
    res.messages[i] = why;
    set_verdict(res, i, Verdict{VerdictKind::Failed, why});
  }
}

/// The lanes engine: each thread runs a LanesKernel group of 16 lanes that pull run indices from
/// one atomic counter; a run writes only its own row, so the result does not depend on threads.
/// An exception that escapes a group (the kernel first turns its runs in flight into failed
/// rows) ends that worker only; the others go on with the remaining runs.
BatchResult run_lanes_batch(const ScenarioConfig& base, const std::vector<std::string>& names,
                            const Eigen::Ref<const RowMatrix>& values, const BatchOptions& options, int n_threads,
                            BatchResult res) {
  const Eigen::Index N = values.rows();
  const LanesKernel kernel(base, names, options.settle_band);
  Interrupt* interrupt = options.interrupt;
  std::atomic<long> counter{0};
  auto next = [&]() -> long {
    if (interrupt != nullptr && interrupt->requested()) return -1;
    const long i = counter.fetch_add(1, std::memory_order_relaxed);
    return i < static_cast<long>(N) ? i : -1;
  };
  auto build = [&](long i, ScenarioConfig& c) {
    for (std::size_t j = 0; j < names.size(); ++j)
      set_parameter(c, names[j], values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)));
    c.validate();
  };
  auto done = [&](long i, const LaneRunResult& r) {
    const std::vector<double> mv = r.metrics.values();
    for (std::size_t k = 0; k < mv.size(); ++k) res.metrics(i, static_cast<Eigen::Index>(k)) = mv[k];
    res.final_state.row(i) = r.metrics.final_state.transpose();
    res.status[static_cast<std::size_t>(i)] = r.metrics.status;
    res.messages[static_cast<std::size_t>(i)] = r.message;
    set_verdict(res, static_cast<std::size_t>(i), judge(r.metrics, r.message, base));
    count_row(options);
  };
  auto failed = [&](long i, const std::exception& e) {
    res.status[static_cast<std::size_t>(i)] = kBatchRunFailed;  // first: the message may not fit
    res.messages[static_cast<std::size_t>(i)] = e.what();
    set_verdict(res, static_cast<std::size_t>(i), Verdict{VerdictKind::Failed, e.what()});
    count_row(options);
  };
  WorkerErrors errors;
  auto worker = [&]() noexcept {
    try {
      kernel.run(next, build, done, failed, interrupt);
    } catch (...) {
      errors.record(std::current_exception());
    }
  };
  run_on_threads(n_threads, interrupt, worker);
  res.interrupted = interrupt != nullptr && interrupt->requested();
  mark_unfinished_rows(res, res.interrupted, errors);
  return res;
}

}  // namespace

void BatchOptions::validate() const {
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const std::string f = "BatchOptions.grid[" + std::to_string(i) + "]";
    detail::require_finite(f, grid[i]);
    if (grid[i] < 0.0) detail::throw_invalid(f, ">= 0", grid[i]);
    if (i > 0 && !(grid[i] > grid[i - 1])) detail::throw_invalid(f, "strictly increasing", grid[i]);
  }
  if (!grid.empty() && trajectory_columns.empty())
    throw std::invalid_argument("BatchOptions.trajectory_columns must not be empty when a grid is given");
  if (!(settle_band > 0.0)) detail::throw_invalid("BatchOptions.settle_band", "> 0", settle_band);
  if (engine != "auto" && engine != "scalar" && engine != "lanes")
    throw std::invalid_argument("BatchOptions.engine must be 'auto', 'scalar' or 'lanes' (got '" + engine + "')");
}

std::string batch_engine(const ScenarioConfig& base, const std::vector<std::string>& names, const BatchOptions& options) {
  options.validate();
  if (options.engine == "scalar") return "scalar";
  const std::string why = lanes_unsupported_reason(base, names);
  if (options.engine == "lanes") {
    if (!options.grid.empty())
      throw std::invalid_argument(
          "engine 'lanes': trajectories (a grid) are not supported, the kernel streams metrics only: use engine "
          "'scalar' or 'auto'");
    if (!why.empty()) throw std::invalid_argument("engine 'lanes': the scenario is not vectorisable: " + why);
    return "lanes";
  }
  return (options.grid.empty() && why.empty()) ? "lanes" : "scalar";
}

int batch_thread_count(int num_threads, long n_runs) {
  // The runs are CPU-bound: threads beyond the cores only cost memory (a stack and, for the
  // lanes engine, a group each), so the count is capped at the core count.
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int n = num_threads <= 0 ? cores : std::min(num_threads, cores);
  if (n_runs < n) n = static_cast<int>(std::max(1L, n_runs));
  return n;
}

BatchResult run_batch(const ScenarioConfig& base, const std::vector<std::string>& names,
                      const Eigen::Ref<const RowMatrix>& values, const BatchOptions& options) {
  options.validate();
  if (static_cast<std::size_t>(values.cols()) != names.size())
    throw std::invalid_argument("run_batch: values has " + std::to_string(values.cols()) + " columns but " +
                                std::to_string(names.size()) + " parameter names were given");
  for (const auto& name : names) (void)get_parameter(base, name);  // unknown name: throws here, not per run
  if (!options.grid.empty() && options.grid.back() > base.options.t_end)
    detail::throw_invalid("BatchOptions.grid (last)", "<= SimulationOptions.t_end", options.grid.back());

  const std::string engine = batch_engine(base, names, options);
  const Eigen::Index N = values.rows();
  BatchResult res;
  res.engine = engine;
  res.metric_names = Metrics::names();
  const Eigen::Index n_metrics = static_cast<Eigen::Index>(res.metric_names.size());
  res.metrics = RowMatrix::Constant(N, n_metrics, kNaN);
  res.final_state = RowMatrix::Constant(N, 6, kNaN);
  res.status.assign(static_cast<std::size_t>(N), kBatchRunFailed);
  res.messages.assign(static_cast<std::size_t>(N), std::string());
  res.verdict.assign(static_cast<std::size_t>(N), VerdictKind::Failed);
  res.verdict_reason.assign(static_cast<std::size_t>(N), "the run did not start");
  res.grid = options.grid;

  // Trajectory columns: the fixed part of the log is the same for every run; controller states
  // come after it and depend on the controller kind, which a parameter cannot change.
  std::vector<int> cols;
  if (!options.grid.empty()) {
    res.trajectory_columns = options.trajectory_columns;
    const std::vector<std::string> available = make_simulator(base).columns();
    for (const auto& c : options.trajectory_columns) {
      const auto it = std::find(available.begin(), available.end(), c);
      if (it == available.end()) {
        std::string list;
        for (const auto& a : available) list += (list.empty() ? "" : ", ") + a;
        throw std::invalid_argument("unknown trajectory column '" + c + "': the log has " + list);
      }
      cols.push_back(static_cast<int>(it - available.begin()));
    }
    res.trajectories = RowMatrix::Constant(
        N, static_cast<Eigen::Index>(options.grid.size() * cols.size()), kNaN);
  }

  auto run_one = [&](Eigen::Index i) {
    const std::size_t si = static_cast<std::size_t>(i);
    try {
      ScenarioConfig c = base;
      for (std::size_t j = 0; j < names.size(); ++j) set_parameter(c, names[j], values(i, static_cast<Eigen::Index>(j)));
      c.validate();
      // Without trajectories a run keeps no log: the memory of a run in flight does not grow with t_end.
      Simulator sim = make_simulator(c);
      sim.set_metrics_settings(options.settle_band, c.verdict.settle_after);
      if (cols.empty()) sim.options().log = LogMode::MetricsOnly;
      const SimulationResult r = sim.run(c.x0, nullptr, options.interrupt);
      const Metrics& m = r.metrics;
      const std::vector<double> mv = m.values();
      for (Eigen::Index k = 0; k < n_metrics; ++k) res.metrics(i, k) = mv[static_cast<std::size_t>(k)];
      res.final_state.row(i) = m.final_state.transpose();
      res.status[si] = m.status;
      res.messages[si] = r.message;
      set_verdict(res, si, judge(m, r.message, c));
      if (!cols.empty()) interpolate_onto_grid(r.log, options.grid, cols, res.trajectories.row(i).data());
    } catch (const std::exception& e) {
      res.status[si] = kBatchRunFailed;
      res.messages[si] = e.what();  // may throw (out of memory): the worker catches it
      set_verdict(res, si, Verdict{VerdictKind::Failed, e.what()});
    } catch (...) {
      res.status[si] = kBatchRunFailed;
      res.messages[si] = "unknown exception";
      set_verdict(res, si, Verdict{VerdictKind::Failed, "unknown exception"});
    }
    count_row(options);
  };

  const int n_threads = batch_thread_count(options.num_threads, static_cast<long>(N));
  if (engine == "lanes") return run_lanes_batch(base, names, values, options, n_threads, std::move(res));
  Interrupt* interrupt = options.interrupt;
  std::atomic<Eigen::Index> next{0};
  WorkerErrors errors;
  auto worker = [&]() noexcept {
    try {
      for (Eigen::Index i = next.fetch_add(1, std::memory_order_relaxed); i < N;
           i = next.fetch_add(1, std::memory_order_relaxed)) {
        if (interrupt != nullptr && interrupt->check()) break;
        run_one(i);
      }
    } catch (...) {
      errors.record(std::current_exception());
    }
  };
  run_on_threads(n_threads, interrupt, worker);
  res.interrupted = interrupt != nullptr && interrupt->requested();
  mark_unfinished_rows(res, res.interrupted, errors);
  return res;
}

}  // namespace hsuv
