"""Run N adversarial cases over every public entry point and count what happened.

    python tests/fuzz_report.py --cases 10000 [--seed 1] [--timeout 5] [--show 5] [--json out.json]

Counts: ok (a result whose status is truthful), refused (TypeError/ValueError naming the field),
unnamed (refused, but the message does not name the field), exception (any other exception),
non_finite_success (success status or good verdict with non-finite states), slow (a truthful
answer, but after more than --timeout seconds: a legitimately long run), hang (no answer within
--hard-timeout) and crash (the worker process died). The cases are those of
tests/python/test_fuzz.py (tests/python/fuzz_cases.py), drawn by hypothesis.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "python"))

from hypothesis import HealthCheck, Phase, given, seed as hseed, settings  # noqa: E402

import fuzz_cases as F  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=1000, help="number of cases (default 1000)")
    p.add_argument("--seed", type=int, default=1, help="hypothesis seed (default 1)")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds per case before it counts as slow (default 5)")
    p.add_argument("--hard-timeout", type=float, default=60.0,
                   help="seconds per case before it counts as a hang (default 60)")
    p.add_argument("--show", type=int, default=5, help="examples to print per bad kind (default 5)")
    p.add_argument("--json", metavar="FILE", help="write the counts and the examples as JSON")
    args = p.parse_args(argv)

    counts = collections.Counter()
    by_entry = collections.defaultdict(collections.Counter)
    examples = collections.defaultdict(list)
    t0 = time.perf_counter()
    runner = F.Runner(timeout=args.timeout, hard_timeout=args.hard_timeout)

    @hseed(args.seed)
    @settings(max_examples=args.cases, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(case=F.any_case)
    def one(case):
        outcome = runner.run(case)
        v = F.verdict_of(outcome)
        counts[v] += 1
        by_entry[case["entry"]][v] += 1
        if v not in ("ok", "refused") and len(examples[v]) < args.show:
            outcome = dict(outcome, answer=outcome["answer"]["kind"] + ": " + outcome["answer"].get("message", "")) \
                if "answer" in outcome else outcome
            examples[v].append({"case": repr(case)[:400], "outcome": outcome})
        n = sum(counts.values())
        if n % 500 == 0:
            print(f"  {n} cases, {time.perf_counter() - t0:.0f} s: {dict(counts)}", file=sys.stderr, flush=True)

    try:
        one()
    finally:
        runner.close()
    total = sum(counts.values())
    refused = counts["refused"] + counts["unnamed"]
    print(f"{total} cases in {time.perf_counter() - t0:.0f} s (seed {args.seed}, {args.timeout:g} s per case)")
    for kind in ("ok", "refused", "unnamed", "exception", "non_finite_success", "slow", "hang",
                 "crash"):
        print(f"  {kind:20s} {counts[kind]}")
    if refused:
        print(f"  messages that do not name the field: {counts['unnamed']} of {refused} "
              f"({100.0 * counts['unnamed'] / refused:.2f} %)")
    print("per entry point: " + "; ".join(f"{e} {dict(c)}" for e, c in sorted(by_entry.items())))
    for kind, cases in examples.items():
        print(f"\n{kind}:")
        for ex in cases:
            print(f"  {ex['case']}\n    -> {ex['outcome']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"counts": counts, "by_entry": by_entry, "examples": examples}, f, indent=1, default=str)
    bad = counts["exception"] + counts["non_finite_success"] + counts["hang"] + counts["crash"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
