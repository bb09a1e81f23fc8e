"""Runs end in bounded time and memory with a truthful status or a clear message: non-finite
derivatives, step-size collapse (status "stalled"), budgets checked before a run starts, Ctrl-C
(KeyboardInterrupt within 0.5 s of SIGINT, measured in a subprocess), batches under an address-space limit.
Mirrors tests/cpp/test_hardening.cpp."""
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import hsuv
from hsuv import _core

TIME_LIMIT = 5.0  # every reproducer ends within this [s]


def timed(f):
    t0 = time.perf_counter()
    r = f()
    return r, time.perf_counter() - t0


# --- non-finite derivatives --------------------------------------------------------------------

def test_dopri5_non_finite_derivative_at_start_ends():
    r, dt = timed(lambda: hsuv.simulate(hsuv.Model(), [1e200, 0, 0, 0, -20, 0], 0.5, integrator="dopri5"))
    assert dt < TIME_LIMIT
    assert r.status == "non_finite_state"
    assert "not finite" in r.message
    assert not r.ok


def test_dopri5_nan_perturbation_ends():
    m = hsuv.Model()
    r, dt = timed(lambda: hsuv.simulate_closed_loop(
        m, hsuv.controllers.sliding_mode(m), [20, 0, 0, 0, -20, 0], 0.5, integrator="dopri5",
        perturbation=hsuv.perturbation(delta_f3=lambda t: math.nan)))
    assert dt < TIME_LIMIT
    assert r.status == "non_finite_state"


def test_montecarlo_with_a_non_finite_sample_ends():
    df, dt = timed(lambda: hsuv.montecarlo(
        "paper-fig3", n=4, uncertainty={"x0.v": {"dist": "uniform", "low": 1e200, "high": 1e200}},
        overrides=["simulation.integrator=dopri5", "simulation.t_end=0.5"], progress=False))
    assert dt < TIME_LIMIT
    assert (df["status"] == int(_core.IntegrationStatus.non_finite_state)).all()


# --- step-size collapse -----------------------------------------------------------------------

def test_pid_upside_down_stalls_in_bounded_time():
    m = hsuv.Model()
    r, dt = timed(lambda: hsuv.simulate_closed_loop(m, hsuv.controllers.pid(), [20, 3.14159, 0, 0.05, -20, 0], 1.0,
                                                    integrator="dopri5"))
    assert dt < TIME_LIMIT
    assert r.status == "stalled", r.message
    assert "stalled at t =" in r.message
    assert len(r) < 20_000  # rows: bounded by the stall window, not max_log_rows


def test_tail_first_reentry_chatter_stalls_in_bounded_time():
    v = hsuv.presets.torpedo_533()
    v.thrust = hsuv.Thrust.table([0, 1.0, 1.1], [29419.95, 29419.95, 0.0])
    r, dt = timed(lambda: hsuv.simulate(hsuv.Model(v, density="physical"), [25, 0, 0, 0.3, -20, 0], 7.5,
                                        integrator="dopri5", rtol=1e-10, atol=1e-10))
    assert dt < TIME_LIMIT
    assert r.status == "stalled", r.message
    assert len(r) < 20_000


def test_ordinary_dopri5_run_does_not_stall():
    r = hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20, 0], 3.0, integrator="dopri5")
    assert r.status == "success", r.message


# --- budgets before the run -----------------------------------------------------------------------

@pytest.mark.parametrize("integrator", ["dopri5", "rk4"])
def test_huge_t_end_refused_up_front(integrator):
    with pytest.raises(ValueError, match="t_end"):
        hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20, 0], 1e300, integrator=integrator)


def test_dopri5_step_budget_refused_up_front():
    with pytest.raises(ValueError, match="max_step"):
        hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20, 0], 100.0, integrator="dopri5", max_step=1e-7)


def test_thread_count_capped():
    assert _core.batch_thread_count(99_999_999, 10**6) == (os.cpu_count() or 1)


# --- Ctrl-C -------------------------------------------------------------------------------------------

SETUP = ("import numpy as np\n"
         "from hsuv.montecarlo import run_batch\n"
         "cfg = hsuv._core.paper_fig3_config()\n"
         "values = np.full((200000, 1), cfg.get_parameter('x0.v'))")
LONG_CALLS = {
    # a long C++ run without Python callbacks (no per-step log: t_eval has two points)
    "simulate": "hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -200, 0], 400.0, dt=1e-5, t_eval=[0.0, 400.0])",
    # a long batch on C++ worker threads, both engines
    "batch_lanes": "run_batch(cfg, ['x0.v'], values, num_threads=2, engine='lanes')",
    "batch_scalar": "run_batch(cfg, ['x0.v'], values, num_threads=2, engine='scalar')",
    # one long step of a stepped run (deep under the surface, 1e-5 s steps, no log)
    "simulator_step": ("o = cfg.options; o.t_end = 400.0; o.dt = 1e-5; o.log = hsuv._core.LogMode.metrics_only; "
                       "cfg.options = o; x = cfg.x0; x[4] = -1e4; cfg.x0 = x; s = hsuv._core.make_simulator(cfg); "
                       "s.reset(cfg.x0); s.step(390.0)"),
    # the generic solver with a Python right-hand side (the interpreter's own check)
    "solve_ode": "hsuv._core.solve_ode(lambda t, y: -y, 0.0, [1.0], 1e9, hsuv._core.IntegratorKind.rk4, dt=1e-6)",
}


def sigint_latency(call: str) -> float:
    """Runs `call` in a fresh interpreter that sends itself SIGINT 1.5 s into it (well inside the C++ part) (from a thread,
    as a terminal's Ctrl-C would arrive) and returns the child's measured time from the signal to
    KeyboardInterrupt caught around the call (process start and exit are not part of it)."""
    code = "\n".join([
        "import os, signal, sys, threading, time, hsuv",
        # a shell's background job inherits SIGINT ignored: give the child Python's own handler
        "signal.signal(signal.SIGINT, signal.default_int_handler)",
        SETUP,
        "def fire():",
        "    time.sleep(1.5)",
        "    sent.append(time.perf_counter())",
        "    os.kill(os.getpid(), signal.SIGINT)",
        "sent = []",
        "threading.Thread(target=fire, daemon=True).start()",
        "try:",
        "    " + call,
        "except KeyboardInterrupt:",
        "    print('interrupted', time.perf_counter() - sent[0], flush=True)",
        "    sys.exit(3)",
        "print('finished', flush=True)",
    ])
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 3, (p.stdout, p.stderr[-2000:])
    words = p.stdout.split()
    assert words[0] == "interrupted"
    return float(words[1])


@pytest.mark.parametrize("name", list(LONG_CALLS))
def test_ctrl_c_raises_keyboard_interrupt_promptly(name):
    latency = sigint_latency(LONG_CALLS[name])
    print(f"{name}: SIGINT -> KeyboardInterrupt in {latency * 1e3:.0f} ms")
    assert latency < 0.5


# --- memory exhaustion in the lanes engine -------------------------------------------------------------

@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS")
def test_lanes_batch_under_address_space_limit_never_terminates():
    code = textwrap.dedent("""
        import resource, hsuv
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        try:
            df = hsuv.montecarlo("paper-fig3", n=1500, num_threads=1500, engine="lanes", progress=False)
            print("rows", len(df), "failed", int((df["status"] == -1).sum()))
        except MemoryError:
            print("memory error")
    """)
    for _ in range(3):
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        assert "terminate" not in p.stderr
        assert "rows 1500" in p.stdout or "memory error" in p.stdout


@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_tiny_control_period_refused_up_front(integrator):
    """Both integrators stop at every sample of a control period: 1e-300 s would be 1e301 steps
    (a fuzz case that ran until killed); it is refused before the run, naming the field."""
    scen = hsuv.load_scenario("paper-fig3", [f"simulation.integrator={integrator}"])
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="control_period"):
        scen.run(control_period=1e-300)
    assert time.perf_counter() - t0 < 5.0
