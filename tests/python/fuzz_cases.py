"""Adversarial cases for every public entry point of hsuv, and a worker process that runs them
under a time limit (used by test_fuzz.py and tests/fuzz_report.py).

A case is plain data: {"entry": ..., "fields": (names the value was given to), ...}. The worker
runs it and answers with an outcome: "result" (with whether its status is truthful), "refused"
(TypeError/ValueError and whether its message names the field), "exception" (anything else),
or, seen from the parent, "hang" (no answer within the time limit) and "crash" (the worker died).
"""
from __future__ import annotations

import math
import multiprocessing as mp
import os
import sys
import tempfile

from hypothesis import strategies as st

# ------------------------------------------------------------------------------------------------
# Values
VEHICLE_FIELDS = ("m", "L", "d", "S", "V", "Jz", "xc", "yc", "lambda11", "lambda22", "lambda26", "lambda66", "Cx",
                  "Cy_alpha", "Cy_delta", "Cy_omega", "mz_alpha", "mz_delta", "mz_omega", "delta_max",
                  "delta_rate_max", "actuator_tau")
ENVIRONMENT_FIELDS = ("rho_water", "rho_air", "g", "x_s")
X0 = [20.0, 0.0, 0.0, 0.0, -20.0, 0.0]
STATE_FIELD = ("initial_state", "x0")  # the argument's name, and the state's name in the core's messages


class Opaque:
    """An object of no expected type (picklable, so cases can cross the process boundary)."""

    def __repr__(self):
        return "Opaque()"


SPECIAL = [None, True, False, "abc", "", "1.0", "nan", b"x", [], [1.0], [True], {}, {"a": 1}, (1, 2), math.nan,
           math.inf, -math.inf, 0, -1, 0.0, -0.0, 1e-300, 5e-324, 1e300, -1e300, 1e200, 2**63, -2**63, 10**30, 1.5,
           0.5, 3, 1 + 2j, Opaque()]
scalars = st.one_of(st.sampled_from(SPECIAL), st.floats(), st.floats(-1e3, 1e3), st.integers(-10**20, 10**20),
                    st.text(max_size=4))
plausible = st.one_of(st.floats(-100.0, 100.0), st.floats(1e-6, 1e6), st.sampled_from([0.0, -1.0, 1e-12, 1e12]))
values = st.one_of(scalars, plausible, st.lists(st.one_of(st.floats(), st.sampled_from(SPECIAL[:12])), max_size=7))


@st.composite
def vectors(draw, n):
    """A vector of n numbers with one adversarial entry, or anything in its place."""
    if draw(st.booleans()):
        v = list(draw(st.lists(st.floats(-50, 50), min_size=n, max_size=n)))
        v[draw(st.integers(0, n - 1))] = draw(scalars)
        return v
    return draw(values)


def _state():
    return st.one_of(vectors(6), st.builds(lambda v, big: [v, 0.0, 0.0, 0.0, -20.0, 0.0] if not big else
                                           [20.0, 0.0, 0.0, v, -20.0, 0.0], st.floats(-1e300, 1e300), st.booleans()))


SIM_OPTIONS = ("t_end", "integrator", "dt", "rtol", "atol", "max_step", "control_hold", "t_eval", "control_period",
               "v_min", "omega_max", "max_steps", "max_log_rows", "event_tol")
INTEGRATORS = st.sampled_from(["rk4", "dopri5"])


@st.composite
def sim_kwargs(draw):
    """Simulation keyword arguments with one of them adversarial; (kwargs, field)."""
    base = draw(INTEGRATORS)
    kw = {"t_end": 0.3, "integrator": base}
    field = draw(st.sampled_from(SIM_OPTIONS))
    kw[field] = draw(values if field not in ("integrator", "control_hold")
                     else st.one_of(values, st.sampled_from(["rk4", "dopri5", "auto", "step", "continuous", "RK4"])))
    return kw, field, base


# ------------------------------------------------------------------------------------------------
# Cases, one strategy per entry point
@st.composite
def model_case(draw):
    which = draw(st.sampled_from(["vehicle", "environment", "options"]))
    if which == "vehicle":
        field = draw(st.sampled_from(VEHICLE_FIELDS))
    elif which == "environment":
        field = draw(st.sampled_from(ENVIRONMENT_FIELDS))
    else:
        field = draw(st.sampled_from(["exit_model", "density", "kappa", "yc_inertia", "vehicle", "environment"]))
    value = draw(st.one_of(values, st.sampled_from(["switch", "paper", "physical", "no", "yes"])))
    return {"entry": "model", "which": which, "field": field, "value": value, "fields": (field,),
            "integrator": draw(INTEGRATORS)}


@st.composite
def simulate_case(draw):
    kw, field, base = draw(sim_kwargs())
    x0 = X0
    if draw(st.booleans()):
        kw = {"t_end": 0.3, "integrator": base}
        x0, field = draw(_state()), STATE_FIELD
    elif draw(st.booleans()):
        kw = {"t_end": 0.3, "integrator": base, "elevator": draw(values)}
        field = "elevator"
    fields = field if isinstance(field, tuple) else (field,)
    return {"entry": "simulate", "x0": x0, "kwargs": kw, "fields": fields, "integrator": kw.get("integrator")}


CONTROLLER_FIELDS = {
    "smc": ("c", "k", "q_s", "delta", "switching", "controller_model"),
    "adaptive_backstepping": ("c", "k", "q_s", "delta", "switching", "gamma", "regressor", "scale", "weights",
                              "phi_max", "backstep", "density_scaled", "saturation_fade", "phi_reference",
                              "controller_model"),
    "feedback_linearization": ("kp", "kd", "controller_model"),
    "pid": ("kp", "ki", "kd", "k_aw", "delta_max"),
}
PERTURBATION_FIELDS = ("delta_f3", "delta_g3", "delta_k3", "phi_amplitude", "phi_omega", "phi_scale", "phi_weights",
                       "density_scaled", "moment_bias", "moment_amplitude", "moment_frequency")


@st.composite
def controller_case(draw):
    kind = draw(st.sampled_from(sorted(CONTROLLER_FIELDS)))
    field = draw(st.sampled_from(CONTROLLER_FIELDS[kind]))
    value = draw(st.one_of(values, vectors(5), st.sampled_from(["sign", "scalar", "vector", "air", "water"])))
    return {"entry": "controller", "kind": kind, "kwargs": {field: value}, "fields": (field,),
            "integrator": draw(INTEGRATORS)}


@st.composite
def closed_loop_case(draw):
    kind = draw(st.sampled_from(sorted(CONTROLLER_FIELDS)))
    kw, field, base = draw(sim_kwargs())
    case = {"entry": "closed_loop", "kind": kind, "x0": X0, "kwargs": kw, "perturbation": {}, "command": {},
            "reference": {}}
    part = draw(st.sampled_from(["sim", "x0", "perturbation", "command", "reference", "nan_function"]))
    if part != "sim":
        kw = {"t_end": 0.3, "integrator": base}
    if part == "x0":
        case["x0"], field = draw(_state()), STATE_FIELD
    elif part == "perturbation":
        field = draw(st.sampled_from(PERTURBATION_FIELDS))
        case["perturbation"] = {field: draw(st.one_of(values, vectors(5)))}
    elif part == "command":
        field = draw(st.sampled_from(["amplitude_deg", "frequency", "offset_deg"]))
        case["command"] = {field: draw(values)}
    elif part == "reference":
        field = draw(st.sampled_from(["k1", "k2"]))
        case["reference"] = {field: draw(values)}
    elif part == "nan_function":
        field = "delta_f3"
        case["perturbation"] = {"delta_f3": ("function", draw(st.sampled_from([math.nan, math.inf, 1e300])))}
    case["kwargs"] = kw
    case["fields"] = field if isinstance(field, tuple) else (field,)
    case["integrator"] = kw.get("integrator")
    return case


SCENARIO_KEYS = {
    "vehicle": ("preset",) + VEHICLE_FIELDS + ("thrust", "delta_max_deg", "delta_rate_max_deg_s", "unknown_key"),
    "environment": ("preset",) + ENVIRONMENT_FIELDS,
    "model": ("exit_model", "density", "kappa", "yc_inertia"),
    "plant_errors": ("m", "Jz", "Cy_alpha", "mz_alpha"),
    "controller": ("type", "model", "c", "k", "q_s", "delta", "switching", "gamma", "regressor", "scale", "weights",
                   "phi_max", "backstep", "density_scaled", "saturation_fade", "kp", "kd", "ki", "k_aw",
                   "elevator_deg"),
    "reference": ("k1", "k2", "wn", "zeta"),
    "command": ("type", "amplitude_deg", "frequency", "t0", "duration", "offset_deg", "times", "values_deg"),
    "perturbation": PERTURBATION_FIELDS,
    "initial": ("v", "alpha_deg", "omega_deg_s", "theta_deg", "x0", "y0"),
    "simulation": SIM_OPTIONS + ("continuous_control",),
}
SCENARIOS = ("paper-fig2", "paper-fig3", "paper-phi2", "paper-fig3-physical", "exit-water-model")
TOML_TEXTS = ["1e30", "inf", "-inf", "nan", "0", "-1", "1.5", "true", "false", '"abc"', "abc", "[1, 2]", "[]",
              "{a = 1}", "1e-300", "1e300", "9999999999999999999999", "[1.0, 2.0, 3.0, 4.0, 5.0]", '"dopri5"', "",
              "[true]", '"table"', "2020-01-01"]


@st.composite
def scenario_case(draw):
    section = draw(st.sampled_from(sorted(SCENARIO_KEYS)))
    key = draw(st.sampled_from(SCENARIO_KEYS[section]))
    if draw(st.booleans()):
        override = f"{section}.{key}=" + draw(st.one_of(st.sampled_from(TOML_TEXTS), st.text(max_size=6)))
    else:  # a dict override: Python values straight in
        override = {f"{section}.{key}": draw(values)}
    return {"entry": "scenario", "name": draw(st.sampled_from(SCENARIOS)), "override": override, "fields": (key,),
            "integrator": draw(INTEGRATORS), "run": draw(st.booleans())}


RUN_OPTIONS = ("integrator", "dt", "rtol", "atol", "t_eval", "t_end", "max_step", "control_period", "control_hold",
               "v_min", "omega_max", "max_steps", "max_log_rows", "event_tol", "continuous_control", "unknown")


@st.composite
def run_case(draw):
    field = draw(st.sampled_from(RUN_OPTIONS))
    return {"entry": "run", "name": draw(st.sampled_from(SCENARIOS)), "kwargs": {field: draw(values)},
            "fields": (field,), "integrator": draw(INTEGRATORS)}


PARAMETER_NAMES = ("plant.m", "vehicle.Jz", "plant.Cy_alpha", "plant.mz_alpha", "environment.rho_water",
                   "controller.k", "controller.gamma", "perturbation.delta_f3", "x0.v", "x0.theta", "plant.nope")


@st.composite
def uncertainty_spec(draw):
    dist = draw(st.sampled_from(["uniform", "normal", "choice", "other", None]))
    keys = {"uniform": ["rel", "low", "high"], "normal": ["rel_sigma", "sigma", "mean"],
            "choice": ["values"]}.get(dist, ["rel"])
    spec = {} if dist is None else {"dist": dist}
    chosen = draw(st.lists(st.sampled_from(keys), min_size=1, max_size=len(keys), unique=True))
    for k in chosen:
        spec[k] = draw(values) if draw(st.booleans()) else draw(plausible)
    return spec, chosen


# Run counts: wrong types, small valid counts and counts too large to be accepted. Valid counts
# of thousands of runs are legitimate long jobs, not adversarial input.
sizes = st.one_of(scalars.filter(lambda v: not (isinstance(v, (int, float)) and not isinstance(v, bool)
                                                and math.isfinite(v) and 50 < v < 1e8)),
                  st.integers(-3, 12), st.sampled_from([10**8, 10**9, 10**12, 2**63, 1e15, 10**30]))


@st.composite
def montecarlo_case(draw):
    kw = {"n": 3, "seed": 0}
    part = draw(st.sampled_from(["n", "seed", "num_threads", "chunk_size", "grid", "engine", "uncertainty",
                                 "uncertainty", "uncertainty"]))
    uncertainty = None
    fields = (part,)
    if part == "uncertainty":
        name = draw(st.sampled_from(PARAMETER_NAMES))
        spec, keys = draw(uncertainty_spec())
        uncertainty = {"parameters": {name: spec}, "sampling": draw(st.sampled_from(["random", "lhs"]))}
        fields = (name,) + tuple(keys) + ("dist",)
    elif part == "grid":
        kw["grid"] = draw(st.one_of(values, st.lists(st.floats(-1, 1), max_size=4)))
    else:
        kw[part] = draw(st.one_of(values, st.sampled_from(["scalar", "lanes", "auto"])) if part == "engine"
                        else sizes if part == "n" else values)
    return {"entry": "montecarlo", "kwargs": kw, "uncertainty": uncertainty, "fields": fields,
            "integrator": draw(INTEGRATORS)}


# Grid steps: wrong types and values, steps of at least 1 ms and steps too small to be accepted;
# valid steps finer than 1 ms make legitimately large jobs.
steps = st.one_of(values.filter(lambda v: not (isinstance(v, (int, float)) and not isinstance(v, bool)
                                               and 1e-16 < v < 1e-3)),
                  st.sampled_from([1e-12, 1e-15, 1e-300, 5e-324]))


@st.composite
def sweep_case(draw):
    kw = {"n": 3, "seed": 0, "chunk_size": 2, "grid_step": 0.1}
    field = draw(st.sampled_from(["n", "seed", "chunk_size", "grid_step", "num_threads"]))
    kw[field] = draw(sizes if field == "n" else steps if field == "grid_step" else values)
    return {"entry": "sweep", "kwargs": kw, "fields": (field,), "integrator": draw(INTEGRATORS)}


# Paths inside the case's temporary directory where a sweep could create them (the suite may run
# as root, who can create directories anywhere).
PATHS = ["{tmp}/no/such/dir/x.csv", "/proc/x.csv", "{tmp}/x.txt", "{tmp}/x.csv", "{tmp}/x.npz", "", "{tmp}",
         "/proc/self/x.png", "{tmp}/x.png", "{tmp}/x.weird", "/dev/null/x.csv"]


@st.composite
def cli_case(draw):
    command = draw(st.sampled_from(["run", "run", "sweep", "dump-config"]))
    bad_scenario = draw(st.integers(0, 9)) == 0
    argv = [command, draw(st.sampled_from(("nope", "/nonexistent.toml") if bad_scenario else SCENARIOS))]
    flag = draw(st.sampled_from({"run": ["--dt", "--integrator", "--out", "--plot", "--set", "--controllers"],
                                 "sweep": ["--n", "--seed", "--chunk-size", "--threads", "--grid-step", "--out",
                                           "--set", "--sampling", "--plot"],
                                 "dump-config": ["--set"]}[command]))
    if flag == "--set":
        section = draw(st.sampled_from(sorted(SCENARIO_KEYS)))
        key = draw(st.sampled_from(SCENARIO_KEYS[section]))
        value, field = f"{section}.{key}=" + draw(st.sampled_from(TOML_TEXTS)), key
    elif flag in ("--out", "--plot"):
        value, field = draw(st.sampled_from(PATHS)), flag.lstrip("-")
    else:
        value = draw(st.one_of(st.sampled_from(["abc", "nan", "inf", "-1", "0", "1e-9", "99999999999", "1.5", "",
                                                "dopri5", "rk4", "lhs"]), st.text(max_size=4)))
        field = flag.lstrip("-").replace("-", "_")
    argv += ["--set", "simulation.t_end=0.3"] if command != "dump-config" else []
    if command == "sweep":
        argv += ["--no-progress", "--n", "2", "--out", "{tmp}/sweep"]
    argv += [flag, value]
    fields = ("scenario", field, flag) if bad_scenario else (field, flag)  # two bad values: either may be named
    return {"entry": "cli", "argv": argv, "fields": fields, "integrator": "dopri5" if "dopri5" in " ".join(argv) else None}


ENTRY_POINTS = {"model": model_case, "simulate": simulate_case, "controller": controller_case,
                "closed_loop": closed_loop_case, "scenario": scenario_case, "run": run_case,
                "montecarlo": montecarlo_case, "sweep": sweep_case, "cli": cli_case}
any_case = st.one_of([s() for s in ENTRY_POINTS.values()])


# ------------------------------------------------------------------------------------------------
# Running a case (inside the worker)
GOOD_VERDICTS = ("tracked", "completed")  # the verdicts that read as success


def _truthful_trajectory(res) -> bool:
    """Non-finite states never with a success status or a good verdict."""
    import numpy as np

    cols = [c for c in ("t", "v", "alpha", "omega", "theta", "x0", "y0") if c in res.columns]
    finite = all(bool(np.all(np.isfinite(res[c]))) for c in cols)
    verdict = getattr(res, "verdict", None)
    good = res.status == "success" or getattr(res, "success", None) is True or str(verdict) in GOOD_VERDICTS
    return finite or not good


def _truthful_table(df) -> bool:
    import numpy as np

    final = df[[c for c in df.columns if c.startswith("final_")]].to_numpy(dtype=float)
    finite = np.all(np.isfinite(final), axis=1) if len(df) else np.ones(0, bool)
    good = df["status"].to_numpy() == 0
    if "verdict" in df.columns:
        good |= df["verdict"].astype(str).isin(GOOD_VERDICTS).to_numpy()
    return bool(np.all(finite | ~good))


def _run(case, tmp):
    import numpy as np  # noqa: F401

    import hsuv
    from hsuv import sweep as hsweep

    entry = case["entry"]
    if entry == "_sleep":  # for testing the harness
        import time

        time.sleep(3600)
    if entry == "_abort":
        os.abort()
    if entry == "model":
        v, e, kw = hsuv.VehicleParams(), hsuv.Environment(), {}
        if case["which"] == "vehicle":
            setattr(v, case["field"], case["value"])
        elif case["which"] == "environment":
            setattr(e, case["field"], case["value"])
        else:
            kw[case["field"]] = case["value"]
        kw.setdefault("vehicle", v)
        kw.setdefault("environment", e)
        model = hsuv.Model(**kw)
        return [hsuv.simulate(model, X0, 0.3, integrator=case["integrator"])]
    if entry == "simulate":
        return [hsuv.simulate(hsuv.Model(), case["x0"], **case["kwargs"])]
    if entry == "controller":
        ctl = hsuv.controllers.make(case["kind"], hsuv.Model(), **case["kwargs"])
        return [hsuv.simulate_closed_loop(hsuv.Model(), ctl, X0, 0.3, integrator=case["integrator"])]
    if entry == "closed_loop":
        model = hsuv.Model()
        ctl = hsuv.controllers.make(case["kind"], model)
        pert = dict(case["perturbation"])
        if isinstance(pert.get("delta_f3"), tuple):
            value = pert["delta_f3"][1]
            pert["delta_f3"] = lambda t: value
        kw = dict(case["kwargs"])
        t_end = kw.pop("t_end", 0.3)
        return [hsuv.simulate_closed_loop(model, ctl, case["x0"], t_end, reference=hsuv.reference_model(**case["reference"]),
                                          command=hsuv.command("sine", **case["command"]),
                                          perturbation=hsuv.perturbation(**pert), **kw)]
    if entry == "scenario":
        scen = hsuv.load_scenario(case["name"], overrides=[f"simulation.integrator={case['integrator']}",
                                                           "simulation.t_end=0.3"])
        scen = scen.with_overrides(case["override"])
        return [scen.run()] if case["run"] else []
    if entry == "run":
        scen = hsuv.load_scenario(case["name"], overrides=["simulation.t_end=0.3",
                                                           f"simulation.integrator={case['integrator']}"])
        return [scen.run(**case["kwargs"])]
    if entry == "montecarlo":
        over = ["simulation.t_end=0.3", f"simulation.integrator={case['integrator']}"]
        return [hsuv.montecarlo("paper-fig3", case["uncertainty"], overrides=over, progress=False, **case["kwargs"])]
    if entry == "sweep":
        scen = hsuv.load_scenario("paper-fig3", overrides=["simulation.t_end=0.3",
                                                           f"simulation.integrator={case['integrator']}"])
        res = hsweep.run_sweep(scen, os.path.join(tmp, "sweep"), progress=False, report=None, force=True,
                               **case["kwargs"])
        return [res.table]
    if entry == "cli":
        import contextlib
        import io

        from hsuv import cli

        argv = [a.replace("{tmp}", tmp) for a in case["argv"]]
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            try:
                code = cli.main(argv)
            except SystemExit as exc:  # --help and the like
                code = exc.code
        return [("cli", code, err.getvalue())]
    raise ValueError(f"unknown entry {entry}")


def names_field(message: str, fields) -> bool:
    low = message.lower()
    return any(str(f).lower() in low for f in fields if f)


def execute(case) -> dict:
    """The outcome of one case (in this process)."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            results = _run(case, tmp)
        except (TypeError, ValueError) as exc:
            return {"kind": "refused", "type": type(exc).__name__, "message": str(exc)[:300],
                    "names_field": names_field(str(exc), case["fields"])}
        except Exception as exc:  # noqa: BLE001 - the point is to see them
            return {"kind": "exception", "type": type(exc).__name__, "message": str(exc)[:300]}
        truthful, detail = True, ""
        flat = []
        for res in results:  # montecarlo with a grid answers (table, trajectories)
            is_cli = isinstance(res, tuple) and len(res) == 3 and isinstance(res[0], str)
            flat += [res] if is_cli or not isinstance(res, tuple) else [r for r in res if hasattr(r, "iloc")]
        for res in flat:
            if isinstance(res, tuple):
                _, code, err = res
                if "Traceback" in err or code not in (0, 1, 2):
                    return {"kind": "exception", "type": "cli", "message": f"exit {code}: {err[-300:]}"}
                if code == 2:
                    return {"kind": "refused", "type": "cli", "message": err[-300:], "names_field":
                            names_field(err, case["fields"])}
            elif hasattr(res, "status") and hasattr(res, "columns") and not hasattr(res, "iloc"):
                if not _truthful_trajectory(res):
                    truthful, detail = False, f"status {res.status} with non-finite states"
            elif hasattr(res, "iloc"):
                if not _truthful_table(res):
                    truthful, detail = False, "a row with status 0 and non-finite final state"
        return {"kind": "result", "truthful": truthful, "detail": detail}


# ------------------------------------------------------------------------------------------------
# The worker process
def _worker(conn, memory_limit):
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    except (ImportError, ValueError, OSError):
        pass
    import warnings

    warnings.simplefilter("ignore")
    import hsuv  # noqa: F401 - imported once, before the first case

    conn.send("ready")
    while True:
        case = conn.recv()
        if case is None:
            return
        conn.send(execute(case))


class Runner:
    """Runs cases in a worker process, one at a time. A case that answers within ``timeout``
    seconds is judged on its answer; one that answers later, within ``hard_timeout``, is "slow"
    (a legitimate but long run, e.g. a tiny step); one that never answers is a "hang". A worker
    that hangs or dies is replaced."""

    def __init__(self, timeout: float = 5.0, hard_timeout: float = 60.0, memory_limit: int = 6 << 30):
        self.timeout, self.hard_timeout, self.memory_limit = timeout, max(hard_timeout, timeout), memory_limit
        self._ctx = mp.get_context("spawn")
        self._proc = None

    def _start(self):
        parent, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_worker, args=(child, self.memory_limit), daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent
        if not parent.poll(60) or parent.recv() != "ready":
            raise RuntimeError("the fuzz worker did not start")

    def _stop(self):
        if self._proc is not None:
            self._proc.kill()
            self._proc.join(5)
            self._proc = None

    def _answer(self, wait):
        if not self._conn.poll(wait):
            return None
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            code = self._proc.exitcode if self._proc is not None else None
            self._stop()
            return {"kind": "crash", "message": f"worker died (exit code {code})"}

    def run(self, case) -> dict:
        if self._proc is None or not self._proc.is_alive():
            self._start()
        try:
            self._conn.send(case)
        except (BrokenPipeError, OSError):
            self._stop()
            return {"kind": "crash", "message": "worker gone before the case"}
        answer = self._answer(self.timeout)
        if answer is not None:
            return answer
        if self._proc.is_alive():
            answer = self._answer(self.hard_timeout - self.timeout)
            if answer is not None:
                return answer if answer["kind"] == "crash" else {
                    "kind": "slow", "message": f"answered after more than {self.timeout:g} s", "answer": answer}
        alive = self._proc.is_alive()
        code = self._proc.exitcode
        self._stop()
        if not alive:
            return {"kind": "crash", "message": f"worker died (exit code {code})"}
        return {"kind": "hang", "message": f"no answer in {self.hard_timeout:g} s"}

    def close(self):
        if self._proc is not None and self._proc.is_alive():
            try:
                self._conn.send(None)
                self._proc.join(5)
            except (BrokenPipeError, OSError):
                pass
        self._stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def verdict_of(outcome) -> str:
    """One word per outcome for counting: ok, refused, unnamed (refused without naming the
    field), exception, non_finite_success, slow, hang, crash."""
    kind = outcome["kind"]
    if kind == "refused":
        return "refused" if outcome["names_field"] else "unnamed"
    if kind == "result":
        return "ok" if outcome["truthful"] else "non_finite_success"
    if kind == "slow":  # judged on its answer too: a slow wrong answer is still wrong
        inner = verdict_of(outcome["answer"])
        return "slow" if inner in ("ok", "refused") else inner
    return kind


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use tests/fuzz_report.py or pytest tests/python/test_fuzz.py")
