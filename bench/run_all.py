"""Runs every performance benchmark and writes bench/results.md (the table) and bench/results.png.

    python bench/run_all.py [--build-dir build-bench] [--repeat 10] [--skip-build]

1. builds the C++ benchmarks (cmake -DHSUV_BUILD_BENCHMARKS=ON, Release) into --build-dir and
   runs the closed-loop, plant and integrator benchmarks with --benchmark_repetitions=R in
   random interleaved order, and the lanes batch benchmarks (the lanes batch) R/3 times (medians);
2. runs bench/bench_python.py (DOPRI5 vs solve_ivp, DOP853 vs DOPRI5, the Python controller, import and CLI start-up,
   one run as the user calls it, hsuv.montecarlo on 1 and 2 threads) against the installed hsuv;
3. writes the table of the targets (measured, target, met) and a bar plot.
Benchmarks are not tests: nothing here asserts, and CI does not run it.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent


def sh(cmd, **kw):
    print("+", " ".join(map(str, cmd)), flush=True)
    return subprocess.run(cmd, check=True, **kw)


def cpp_benchmarks(build, repeat, skip_build):
    if not skip_build:
        sh(["cmake", "-S", str(ROOT), "-B", str(build), "-DHSUV_BUILD_BENCHMARKS=ON", "-DCMAKE_BUILD_TYPE=Release"],
           stdout=subprocess.DEVNULL)
        sh(["cmake", "--build", str(build), "-j", str(os.cpu_count() or 2), "--target", "hsuv_bench"],
           stdout=subprocess.DEVNULL)
    med = {}
    # The closed-loop step vs the hand-written loop (and the plant / integrator figures): repetitions in random interleaved order, so
    # the baseline and hsuv see the same machine (the ratio of medians is what is reported).
    # The lanes batch: one iteration per repetition (1,000 runs each), fewer repetitions.
    for name, flt, reps in (("bench_cpp.json", "ClosedLoop|PlantRhs|PaperFig2", repeat),
                            ("bench_lanes.json", "Lanes", max(3, repeat // 3))):
        out = build / name
        sh([str(build / "hsuv_bench"), f"--benchmark_filter={flt}", f"--benchmark_repetitions={reps}",
            "--benchmark_enable_random_interleaving=true", "--benchmark_report_aggregates_only=true",
            f"--benchmark_out={out}", "--benchmark_out_format=json"], stdout=subprocess.DEVNULL)
        data = json.loads(out.read_text())
        for b in data["benchmarks"]:
            if b.get("aggregate_name") == "median":
                med[b["run_name"]] = b
    return med


def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return f"{cpu}, {os.cpu_count()} cores, {platform.platform()}, Python {platform.python_version()}, " \
           f"load average at start {load[0]:.2f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default=str(ROOT / "build-bench"))
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--skip-build", action="store_true")
    args = ap.parse_args(argv)
    mach = machine()
    med = cpp_benchmarks(pathlib.Path(args.build_dir), args.repeat, args.skip_build)
    py_json = pathlib.Path(args.build_dir) / "bench_python.json"
    sh([sys.executable, str(HERE / "bench_python.py"), "--repeat", str(args.repeat), "--json", str(py_json)])
    py = json.loads(py_json.read_text())

    def ns_step(name):
        b = med.get(name)
        return float(b["ns_per_step"]) * 1e9 if b and "ns_per_step" in b else float("nan")  # s -> ns

    base, hs, fig3 = ns_step("BM_ClosedLoopBaseline"), ns_step("BM_ClosedLoopHsuv"), ns_step("BM_ClosedLoopHsuvFig3")
    paired = med.get("BM_ClosedLoopPaired", {})
    r1 = float(paired.get("ratio", float("nan")))
    pb, ph = float(paired.get("baseline_ns_per_step", float("nan"))), float(paired.get("hsuv_ns_per_step", float("nan")))

    def lanes(engine, threads):
        b = med.get(f"BM_LanesFig3{engine}/{threads}/iterations:1/real_time")
        if not b:
            return float("nan"), float("nan")
        return float(b["ns_per_eval"]), float(b["items_per_second"])

    (s1_ns, s1_rps), (s2_ns, s2_rps) = lanes("Scalar", 1), lanes("Scalar", 2)
    (l1_ns, l1_rps), (l2_ns, l2_rps) = lanes("Lanes", 1), lanes("Lanes", 2)
    per_core, scaling = s1_ns / l1_ns, l2_rps / l1_rps

    def dopri5_rps(engine):
        b = med.get(f"BM_LanesFig3Dopri5{engine}/1/iterations:1/process_time")
        return float(b["items_per_second"]) if b else float("nan")

    d5s_rps, d5l_rps = dopri5_rps("Scalar"), dopri5_rps("Lanes")
    hand = med.get("BM_LanesHandPaired/iterations:5/real_time", {})
    hand_ratio = float(hand.get("lanes_over_hand", float("nan")))
    adaptive = d5l_rps / d5s_rps
    t2 = {r["rtol"]: r for r in py["target2"]}[1e-8]
    t3 = py["target3"]
    d8 = py["dop853"]
    t5 = py["target5"]
    gy = py["gym"]
    g5, g1 = gy["0.05"], gy["0.01"]
    uc, mc = py["user_call"], py["montecarlo"]
    user_ratio, cli_ratio = uc["scenario_run_vs_core"] * r1, uc["cli_run_vs_core"] * r1
    mcs = mc["mc"]
    rows = [
        ("closed-loop RK4 step vs hand-written baseline (BM_ClosedLoopPaired: alternating runs)",
         f"{ph:.0f} ns / {pb:.0f} ns = {r1:.2f}x", "<= 1.3x", r1 <= 1.3),
        ("DOPRI5 rtol 1e-8 vs solve_ivp RK45 (Python RHS), wall", f"{t2['speedup']:.0f}x", ">= 100x",
         t2["speedup"] >= 100),
        ("DOPRI5 accuracy (max theta error vs DOP853 1e-12)", f"hsuv {t2['hsuv_err']:.1e}, scipy {t2['scipy_err']:.1e}",
         "hsuv <= scipy", t2["hsuv_err"] <= t2["scipy_err"]),
        ("DOPRI5 RHS evaluations at equal accuracy (rtol 1e-8 for scipy)",
         f"hsuv {t2['eq_rhs']} (rtol {t2['eq_rtol']:.2g}, err {t2['eq_err']:.1e}), scipy {t2['scipy_rhs']}",
         "hsuv <= scipy", t2["eq_rhs"] <= t2["scipy_rhs"]),
        ("DOPRI5 RHS evaluations at equal rtol 1e-8", f"hsuv {t2['hsuv_rhs']}, scipy {t2['scipy_rhs']}",
         "(information)", t2["hsuv_rhs"] <= t2["scipy_rhs"]),
        ("DOP853 vs DOPRI5 RHS evaluations at rtol 1e-10 (paper-fig2, a row per step)",
         f"{d8['dop853']['rhs']} vs {d8['dopri5']['rhs']}: {100 * d8['rhs_saving']:.0f} % fewer "
         f"(final-state error {d8['dop853']['final_err']:.1e} vs {d8['dopri5']['final_err']:.1e})",
         ">= 30 % fewer", d8["rhs_saving"] >= 0.30),
        ("Python controller in the C++ loop", f"{t3['ns_per_sample']:.0f} ns / sample", "<= 500 ns",
         t3["ns_per_sample"] <= 500),
        ("batch of 1,000 fig3 runs: lanes kernel per evaluation per core (1 thread)",
         f"{l1_ns:.1f} ns ({per_core:.1f}x the scalar loop's {s1_ns:.0f} ns)", "<= 14 ns", l1_ns <= 14.0),
        ("batch of 1,000 fig3 runs: lanes kernel vs a hand-written SIMD loop of the same equations (glibc's vector "
         "math, fused multiply-adds; BM_LanesHandPaired: alternating runs, 1 thread)",
         f"{float(hand.get('lanes_ns_per_eval', float('nan'))):.1f} ns / "
         f"{float(hand.get('hand_ns_per_eval', float('nan'))):.1f} ns = {hand_ratio:.2f}x "
         f"(with hsuv's math and no fused multiply-add: {float(hand.get('hand_hsuv_ns_per_eval', float('nan'))):.1f} ns)",
         "<= 1.03x", hand_ratio <= 1.03),
        ("batch of 1,000 fig3 runs, DOPRI5 rtol 1e-8: adaptive lanes vs the scalar batch per core (CPU time)",
         f"{adaptive:.1f}x ({d5s_rps:.0f} -> {d5l_rps:.0f} runs/s)", ">= 3x", adaptive >= 3.0),
        ("batch of 1,000 fig3 runs: lanes kernel 2-thread scaling",
         f"{scaling:.2f}x ({l1_rps:.0f} -> {l2_rps:.0f} runs/s)", ">= 1.9x", scaling >= 1.9),
        ("one RK4 run as the user calls it: Scenario.run() vs hand-written loop (Python/C++ CPU time x paired ratio)",
         f"{uc['scenario_run_vs_core']:.3f} x {r1:.2f} = {user_ratio:.2f}x", "<= 1.05x", user_ratio <= 1.05),
        ("hsuv run paper-fig2 in process (TOML load, run, printed metrics) vs hand-written loop",
         f"{uc['cli_run_vs_core']:.2f} x {r1:.2f} = {cli_ratio:.2f}x", "<= 1.05x", cli_ratio <= 1.05),
        (f"hsuv.montecarlo 2-thread scaling ({mc['n']:,} fig3 runs): wall (load {mc['load_min']:.1f}-{mc['load_max']:.1f}); "
         "CPU estimate for an idle machine",
         f"{mcs['wall_ratio']:.2f}x; {mcs['estimated_scaling']:.2f}x (CPU per run 2/1 threads {mcs['cpu_per_run_ratio']:.3f})",
         ">= 1.9x", mcs["wall_ratio"] >= 1.9),
        ("import hsuv", f"{t5['import_ms']:.0f} ms (self-reported {t5['import_self_reported_ms']:.0f} ms)",
         "< 150 ms", t5["import_ms"] < 150),
        ("hsuv run paper-fig2 (no plot, whole process)", f"{t5['run_fig2_ms']:.0f} ms", "< 1000 ms",
         t5["run_fig2_ms"] < 1000),
        (f"gymnasium vector env, {gy['num_envs']} runs, one core: env steps per second",
         f"{g5['vector']:,.0f} /s (control period 0.05 s), {g1['vector']:,.0f} /s (0.01 s)", ">= 100,000 /s",
         g5["vector"] >= 1e5),
    ]
    lines = ["# Performance results", "", f"Machine: {mach}.", "",
             f"Medians of {args.repeat} repetitions (C++ in random interleaved order; the lanes batch: "
             f"{max(3, args.repeat // 3)}). Reproduce: `python bench/run_all.py`.", "",
             "| what | measured | required | met |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {'yes' if d else 'NO'} |" for a, b, c, d in rows]
    lines += ["", "## Details", "",
              f"- the closed-loop step vs the hand-written loop, separate benchmarks (each run hot after its own kind): BM_ClosedLoopHsuv {hs:.0f} ns, "
              f"BM_ClosedLoopBaseline {base:.0f} ns per step: {hs / base:.2f}x",
              f"- fig3 through hsuv (scalar single-run loop): {fig3:.0f} ns per step",
              f"- the lanes batch (`hsuv_bench --benchmark_filter=Lanes`, 1,000 paper-fig3 runs): ns per evaluation "
              f"per core scalar {s1_ns:.0f} / lanes {l1_ns:.0f} (1 thread), {s2_ns:.0f} / {l2_ns:.0f} (2 threads); "
              f"runs/s scalar {s1_rps:.0f} / {s2_rps:.0f}, lanes {l1_rps:.0f} / {l2_rps:.0f} (1 / 2 threads)",
              "- DOPRI5 vs solve_ivp, both tolerances:", ""]
    lines += ["| rtol | hsuv ms | hsuv RHS | hsuv err | scipy ms | scipy RHS | scipy err | speed-up | "
              "hsuv at equal accuracy: rtol, RHS, err |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in py["target2"]:
        lines.append(f"| {r['rtol']:.0e} | {r['hsuv_ms']:.2f} | {r['hsuv_rhs']} | {r['hsuv_err']:.1e} | "
                     f"{r['scipy_ms']:.0f} | {r['scipy_rhs']} | {r['scipy_err']:.1e} | {r['speedup']:.0f}x | "
                     f"{r['eq_rtol']:.2g}, {r['eq_rhs']}, {r['eq_err']:.1e} |")
    lines += ["", f"- DOP853 vs DOPRI5 on paper-fig2 at rtol {d8['rtol']:.0e} (atol 1e-2 rtol), final-state error "
              f"against DOP853 at rtol {d8['reference_rtol']:.0e} (which differs from DOPRI5 there by "
              f"{d8['reference_spread']:.1e}):", "",
              "| integrator | RHS | steps | rejected | ms | final-state error | theta error |", "|---|---|---|---|---|---|---|"]
    for k in ("dopri5", "dop853"):
        r = d8[k]
        lines.append(f"| {k} | {r['rhs']} | {r['steps']} | {r['rejected']} | {r['ms']:.2f} | {r['final_err']:.1e} | "
                     f"{r['theta_err']:.1e} |")
    bc = mc["batch"]
    lines += ["", f"- one run as the user calls it (paper-fig2, CPU time, medians of {uc['samples']} interleaved): bare C++ run "
              f"{uc['core_ms']:.2f} ms, Scenario.run() {uc['scenario_run_ms']:.2f} ms, `hsuv run paper-fig2` in process "
              f"{uc['cli_run_ms']:.2f} ms",
              f"- hsuv.montecarlo vs the bare batch, {mc['n']:,} paper-fig3 runs, 1 / 2 threads (load average "
              f"{mc['load_min']:.1f}-{mc['load_max']:.1f}): montecarlo wall {mcs['wall1_s']:.3f} / {mcs['wall2_s']:.3f} s, "
              f"CPU {mcs['cpu1_s']:.3f} / {mcs['cpu2_s']:.3f} s, serial part on 2 threads {1e3 * mcs['serial2_s']:.0f} ms; "
              f"batch wall {bc['wall1_s']:.3f} / {bc['wall2_s']:.3f} s ({bc['wall_ratio']:.2f}x), "
              f"CPU estimate {bc['estimated_scaling']:.2f}x"]
    lines += ["", f"- the Python controller: open loop {t3['open_loop_ms']:.1f} ms, Python controller {t3['python_ms']:.1f} ms, "
              f"C++ SMC {t3['cpp_smc_ms']:.1f} ms for {t3['samples']} samples",
              f"- import and CLI start-up: bare interpreter {t5['interpreter_ms']:.0f} ms",
              "- the gymnasium environment (paper-fig3-physical, RK4 dt 1 ms, randomised plants, resets included), "
              "env steps per second:", "",
              "| control period | one env | native vector env | SyncVectorEnv | bare Simulator.step | C++ share |",
              "|---|---|---|---|---|---|"]
    for key, g in (("0.05", g5), ("0.01", g1)):
        lines.append(f"| {key} s | {g['single']:,.0f} | {g['vector']:,.0f} | {g['sync_vector']:,.0f} | "
                     f"{g['simulator_step']:,.0f} | {100 * g['cpp_share_of_vector']:.0f} % |")
    lines += [""]
    (HERE / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ax[0].bar(["baseline", "hsuv fig2", "hsuv fig3"], [base, hs, fig3], color=["grey", "C0", "C1"])
        ax[0].axhline(1.3 * base, color="k", ls="--", label="1.3x baseline")
        ax[0].set_ylabel("ns per RK4 step")
        ax[0].legend()
        ax[0].set_title("closed-loop RK4 step")
        names = [f"{r['rtol']:.0e}" for r in py["target2"]]
        ax[1].bar([n + " hsuv" for n in names], [r["hsuv_ms"] for r in py["target2"]], color="C0")
        ax[1].bar([n + " scipy" for n in names], [r["scipy_ms"] for r in py["target2"]], color="C3")
        ax[1].set_yscale("log")
        ax[1].set_ylabel("wall time [ms]")
        ax[1].set_title("paper-fig2 closed loop, DOPRI5 vs solve_ivp RK45")
        fig.tight_layout()
        fig.savefig(HERE / "results.png", dpi=110)
    except ImportError:
        print("matplotlib missing: no plot")


if __name__ == "__main__":
    main()
