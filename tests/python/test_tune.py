"""Robust gain tuning (hsuv.tune): it improves a bad start, is deterministic for a seed, resumes
from its log without recomputing, refuses bad input, is judged on a held-out sample, and runs
from the CLI. Small: 16 runs of 7 s per candidate, a few generations."""
import json
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("pandas")

import hsuv  # noqa: E402
from hsuv.montecarlo import success_rate  # noqa: E402

SCEN = "paper-fig3-physical"
SHORT = ["simulation.t_end=7"]  # the verdict's settling window starts at 6 s
BAD = SHORT + ["controller.c=1", "controller.k=1"]  # the adaptive law too soft: no run tracked
GAINS = {"controller.c": (1.0, 20.0), "controller.k": (1.0, 30.0)}
SMALL = dict(n=16, seed=0, maxiter=2, popsize=3, progress=False)


def p95(values):
    return float(np.quantile(np.asarray(values, dtype=float), 0.95, method="higher"))


def test_improves_a_bad_start_and_the_numbers_are_those_of_montecarlo():
    res = hsuv.tune(SCEN, GAINS, objective="p95_max_e1_settled", overrides=BAD, **SMALL)
    assert res.initial_gains == {"controller.c": 1.0, "controller.k": 1.0}
    assert res.after < 0.5 * res.before
    assert res.success_before == 0.0 and res.success_after > 0.5
    for g, (lo, hi) in GAINS.items():
        assert lo <= res.gains[g] <= hi
    # the same statistic from an independent Monte Carlo of the same sample with the gains set
    for gains, value, rate in ((res.initial_gains, res.before, res.success_before),
                               (res.gains, res.after, res.success_after)):
        ov = BAD + [f"{k}={v!r}" for k, v in gains.items()]
        df = hsuv.montecarlo(SCEN, n=16, seed=0, overrides=ov, progress=False)
        assert value == pytest.approx(p95(df.max_e1_settled), rel=1e-9)
        assert rate == success_rate(df)
    assert res.evaluations == len({tuple(h["gains"].values()) for h in res.history})
    assert len(res.history) >= res.evaluations >= 3 * 2 * (res.generations + 1) - 1


def test_a_toy_objective_finds_its_minimum():
    target = 7.0

    def distance(table):  # the gain's column is in the table of each candidate
        return float((table["controller.k"].iloc[0] - target) ** 2)

    res = hsuv.tune(SCEN, {"controller.k": (1.0, 30.0)}, objective=distance, overrides=SHORT,
                    n=2, seed=3, maxiter=6, popsize=5, tol=0.0, progress=False)
    assert res.before == pytest.approx(1.0)  # the scenario's k = 8
    assert res.after < res.before and abs(res.gains["controller.k"] - target) < 1.0
    assert res.objective == "test_a_toy_objective_finds_its_minimum.<locals>.distance"


def test_deterministic_for_a_seed():
    a = hsuv.tune(SCEN, GAINS, objective="p95_max_e1_after_exit", overrides=BAD, **SMALL)
    b = hsuv.tune(SCEN, GAINS, objective="p95_max_e1_after_exit", overrides=BAD, **SMALL)
    assert a.gains == b.gains and a.after == b.after and a.history == b.history
    c = hsuv.tune(SCEN, GAINS, objective="p95_max_e1_after_exit", overrides=BAD, **dict(SMALL, seed=1))
    assert c.history != a.history


def test_resume_from_the_log_recomputes_nothing(tmp_path):
    log = tmp_path / "tune.jsonl"
    full = hsuv.tune(SCEN, GAINS, overrides=BAD, objective="p95_max_e1_settled", log=log, **SMALL)
    lines = log.read_text().splitlines()
    assert json.loads(lines[0])["hsuv_tune"] == 1 and len(lines) == 1 + full.evaluations
    again = hsuv.tune(SCEN, GAINS, overrides=BAD, objective="p95_max_e1_settled", resume=log, **SMALL)
    assert again.evaluations == 0 and again.resumed == full.evaluations
    assert all(h["cached"] for h in again.history)
    assert again.gains == full.gains and again.after == full.after
    # a tuning stopped midway (and a line cut by the kill): only the missing candidates are run
    kept = 5
    log.write_text("\n".join(lines[:1 + kept]) + "\n" + lines[1 + kept][:10])
    part = hsuv.tune(SCEN, GAINS, overrides=BAD, objective="p95_max_e1_settled", log=log, resume=True, **SMALL)
    assert part.evaluations == full.evaluations - kept and part.resumed == kept
    assert part.gains == full.gains and part.history == [dict(h, cached=p["cached"]) for h, p in
                                                         zip(full.history, part.history)]
    # the log is whole again: a third run computes nothing
    third = hsuv.tune(SCEN, GAINS, overrides=BAD, objective="p95_max_e1_settled", log=log, resume=True, **SMALL)
    assert third.evaluations == 0
    # another tuning's log is refused
    with pytest.raises(ValueError, match="another tuning"):
        hsuv.tune(SCEN, GAINS, overrides=BAD, objective="success_rate", resume=log, **SMALL)


def settled_p95(stop_after=None):
    """The p95 of max |e1| settled as a callable; it interrupts the tuning after stop_after calls
    (the same qualified name either way, so both tunings share their log)."""
    calls = [0]

    def objective(table):
        calls[0] += 1
        if stop_after is not None and calls[0] > stop_after:
            raise KeyboardInterrupt
        return p95(table.max_e1_settled)
    return objective


def test_a_tuning_interrupted_midway_resumes_where_it_stopped(tmp_path):
    log = tmp_path / "tune.jsonl"
    full = hsuv.tune(SCEN, GAINS, overrides=BAD, objective=settled_p95(), **SMALL)
    with pytest.raises(KeyboardInterrupt):
        hsuv.tune(SCEN, GAINS, overrides=BAD, objective=settled_p95(stop_after=10), log=log, **SMALL)
    logged = len(log.read_text().splitlines()) - 1
    assert 0 < logged < full.evaluations
    resumed = hsuv.tune(SCEN, GAINS, overrides=BAD, objective=settled_p95(), log=log, resume=True, **SMALL)
    assert resumed.resumed == logged and resumed.evaluations == full.evaluations - logged
    assert resumed.gains == full.gains and resumed.after == full.after


@pytest.mark.parametrize("gains, objective, match", [
    ({"controller.cc": (1, 2)}, "success_rate", r"unknown parameter name 'controller.cc'"),
    ({"controller.c": (5, 5)}, "success_rate", r"gains\['controller.c'\]: low must be < high .*5\.0"),
    ({"controller.c": (9, 2)}, "success_rate", r"low = 9\.0, high = 2\.0"),
    ({"controller.c": 3}, "success_rate", r"gains\['controller.c'\] must be a pair"),
    ({"controller.kp": (1, 2)}, "success_rate", r"'controller.kp' is not a setting of the scenario's law"),
    ({"plant.Cy_alpha": (1, 2)}, "success_rate", r"'plant.Cy_alpha' is also drawn by the uncertainty"),
    ({}, "success_rate", r"gains must be a non-empty mapping"),
    (GAINS, "p99", r"objective must be one of .*'p99'"),
])
def test_bad_input_is_refused(gains, objective, match):
    with pytest.raises(ValueError, match=match):
        hsuv.tune(SCEN, gains, objective=objective, **SMALL)


@pytest.mark.parametrize("returned", [None, float("nan"), "good"])
def test_an_objective_that_returns_no_number_is_refused(returned):
    with pytest.raises(ValueError, match=rf"junk' returned {re.escape(repr(returned))} .*must be a number"):
        def junk(table):
            return returned
        hsuv.tune(SCEN, GAINS, objective=junk, overrides=SHORT, **dict(SMALL, n=2))


def test_progress_bar_and_bad_sizes(capsys):
    pytest.importorskip("tqdm")
    hsuv.tune(SCEN, {"controller.k": (1.0, 30.0)}, overrides=SHORT, n=2, maxiter=1, popsize=2, progress=True)
    assert "tune paper-fig3-physical" in capsys.readouterr().err
    for key, value, match in (("n", 0, "n must be >= 1, got 0"), ("maxiter", -1, "maxiter must be >= 0, got -1"),
                              ("tol", -0.5, r"tol must be >= 0 \(got -0.5\)"),
                              ("engine", "fast", "engine must be auto, scalar or lanes .*'fast'")):
        with pytest.raises(ValueError, match=match):
            hsuv.tune(SCEN, GAINS, **dict(SMALL, **{key: value}))


def test_validate_uses_a_held_out_sample():
    res = hsuv.tune(SCEN, GAINS, overrides=BAD, objective="p95_max_e1_settled", **SMALL)
    with pytest.raises(ValueError, match="seed must differ from the tuning seed"):
        res.validate(seed=0)
    v = res.validate(n=24, seed=5)
    for gains, rate, value in ((res.initial_gains, v.success_before, v.before), (res.gains, v.success_after, v.after)):
        df = hsuv.montecarlo(SCEN, n=24, seed=5, overrides=BAD + [f"{k}={x!r}" for k, x in gains.items()],
                             progress=False)
        assert rate == success_rate(df)
        assert value == pytest.approx(p95(df.max_e1_settled), rel=1e-9)
    assert v.success_after > v.success_before
    assert "held-out sample n = 24, seed = 5" in v.summary()


def test_cli_tune_runs_and_resumes(tmp_path, capsys):
    from hsuv.cli import main

    log = tmp_path / "t.jsonl"
    argv = ["tune", SCEN, "--gain", "controller.c=2:10", "--gain", "controller.k=2:20", "--n", "8",
            "--maxiter", "1", "--popsize", "2", "--set", "simulation.t_end=6.5", "--log", str(log),
            "--validate-n", "8", "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "tuned paper-fig3-physical: success_rate" in out and "held-out sample n = 8, seed = 1" in out
    assert main(argv) == 0
    assert "0 candidates simulated" in capsys.readouterr().out
    assert main(["tune", SCEN, "--gain", "controller.c=2"]) == 2
    assert "NAME=LOW:HIGH" in capsys.readouterr().err


def test_import_hsuv_stays_light_and_the_module_is_callable():
    code = ("import sys, hsuv; print('hsuv.tune' in sys.modules, 'scipy.optimize' in sys.modules); "
            "import hsuv.tune; print(callable(hsuv.tune), hsuv.tune.TuneResult.__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False", "True", "TuneResult"]
    assert "tune" in hsuv.__all__
