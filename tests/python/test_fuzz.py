"""Property-based fuzzing of every public entry point (hypothesis): adversarial values for one
field at a time of Model, simulate, simulate_closed_loop, the controllers, load_scenario with
overrides, Scenario.run, montecarlo, run_sweep and the CLI. Each case runs in a worker process
under a time limit and must end in a TypeError/ValueError whose message names the field, or in a
result whose status (and verdict) is truthful: never a hang, a crash, another exception or a
success with non-finite states.

CI runs a fixed-seed budget (FUZZ_EXAMPLES per entry point, about two minutes in all);
HSUV_FUZZ_EXAMPLES=N runs N examples per entry point with a random seed (see docs/testing.md).
"""
import os
import sys

import pytest

pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, seed, settings  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fuzz_cases as F  # noqa: E402

FUZZ_EXAMPLES = 200
EXAMPLES = int(os.environ.get("HSUV_FUZZ_EXAMPLES", FUZZ_EXAMPLES))
FIXED_SEED = "HSUV_FUZZ_EXAMPLES" not in os.environ


@pytest.fixture(scope="module")
def runner():
    with F.Runner(timeout=5.0, hard_timeout=30.0) as r:
        yield r


def check(outcome, case):
    verdict = F.verdict_of(outcome)
    assert verdict in ("ok", "refused", "slow"), (verdict, outcome, case)


def fuzz(entry):
    strategy = F.ENTRY_POINTS[entry]()

    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=FIXED_SEED,
              suppress_health_check=list(HealthCheck), print_blob=True)
    @given(case=strategy)
    def test(runner, case):
        check(runner.run(case), case)

    test.__name__ = f"test_fuzz_{entry}"
    return seed(20261215)(test) if FIXED_SEED else test


test_fuzz_model = fuzz("model")
test_fuzz_simulate = fuzz("simulate")
test_fuzz_controller = fuzz("controller")
test_fuzz_closed_loop = fuzz("closed_loop")
test_fuzz_scenario = fuzz("scenario")
test_fuzz_run = fuzz("run")
test_fuzz_montecarlo = fuzz("montecarlo")
test_fuzz_sweep = fuzz("sweep")
test_fuzz_cli = fuzz("cli")


def test_the_worker_reports_hangs_and_crashes():
    """The harness itself: a case that sleeps is a hang, one that kills its process a crash."""
    with F.Runner(timeout=1.0, hard_timeout=2.0) as r:
        assert F.verdict_of(r.run({"entry": "_sleep", "fields": ()})) == "hang"
        assert F.verdict_of(r.run({"entry": "_abort", "fields": ()})) == "crash"
        assert F.verdict_of(r.run({"entry": "simulate", "x0": F.X0, "kwargs": {"t_end": 0.1}, "fields": ()})) == "ok"
