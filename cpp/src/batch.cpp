#include "hsuv/batch.hpp"

#include "hsuv/lanes.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <thread>

namespace hsuv {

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

void set_verdict(BatchResult& res, std::size_t i, Verdict v) {
  res.verdict[i] = v.kind;
  res.verdict_reason[i] = std::move(v.reason);
}

/// The lanes engine: each thread runs a LanesKernel group of 16 lanes that pull run indices from
/// one atomic counter; a run writes only its own row, so the result does not depend on threads.
BatchResult run_lanes_batch(const ScenarioConfig& base, const std::vector<std::string>& names,
                            const Eigen::Ref<const RowMatrix>& values, const BatchOptions& options, int n_threads,
                            BatchResult res) {
  const Eigen::Index N = values.rows();
  const LanesKernel kernel(base, names, options.settle_band);
  std::atomic<long> counter{0};
  auto next = [&]() -> long {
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
  };
  auto failed = [&](long i, const std::exception& e) {
    res.status[static_cast<std::size_t>(i)] = kBatchRunFailed;
    res.messages[static_cast<std::size_t>(i)] = e.what();
    set_verdict(res, static_cast<std::size_t>(i), Verdict{VerdictKind::Failed, e.what()});
  };
  auto worker = [&]() { kernel.run(next, build, done, failed); };
  if (n_threads <= 1) {
    worker();
    return res;
  }
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(n_threads));
  try {
    for (int t = 0; t < n_threads; ++t) pool.emplace_back(worker);
  } catch (...) {
    for (auto& th : pool) th.join();
    if (pool.empty()) worker();
    return res;
  }
  for (auto& th : pool) th.join();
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
  int n = num_threads;
  if (n <= 0) n = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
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
      const Simulator sim = make_simulator(c);
      const SimulationResult r = sim.run(c.x0);
      const Metrics m = compute_metrics(r, c.plant_vehicle.delta_max, options.settle_band, c.verdict.settle_after);
      const std::vector<double> mv = m.values();
      for (Eigen::Index k = 0; k < n_metrics; ++k) res.metrics(i, k) = mv[static_cast<std::size_t>(k)];
      res.final_state.row(i) = m.final_state.transpose();
      res.status[si] = m.status;
      res.messages[si] = r.message;
      set_verdict(res, si, judge(m, r.message, c));
      if (!cols.empty()) interpolate_onto_grid(r.log, options.grid, cols, res.trajectories.row(i).data());
    } catch (const std::exception& e) {
      res.status[si] = kBatchRunFailed;
      res.messages[si] = e.what();
      set_verdict(res, si, Verdict{VerdictKind::Failed, e.what()});
    } catch (...) {
      res.status[si] = kBatchRunFailed;
      res.messages[si] = "unknown exception";
      set_verdict(res, si, Verdict{VerdictKind::Failed, "unknown exception"});
    }
  };

  const int n_threads = batch_thread_count(options.num_threads, static_cast<long>(N));
  if (engine == "lanes") return run_lanes_batch(base, names, values, options, n_threads, std::move(res));
  if (n_threads <= 1) {
    for (Eigen::Index i = 0; i < N; ++i) run_one(i);
    return res;
  }
  std::atomic<Eigen::Index> next{0};
  auto worker = [&]() {
    for (Eigen::Index i = next.fetch_add(1, std::memory_order_relaxed); i < N;
         i = next.fetch_add(1, std::memory_order_relaxed))
      run_one(i);
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(n_threads));
  try {
    for (int t = 0; t < n_threads; ++t) pool.emplace_back(worker);
  } catch (...) {  // could not start a thread: the started ones finish all runs
    for (auto& th : pool) th.join();
    if (pool.empty()) worker();
    return res;
  }
  for (auto& th : pool) th.join();
  return res;
}

}  // namespace hsuv
