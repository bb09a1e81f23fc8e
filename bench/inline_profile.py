"""Where an inlined kernel's instructions go: callgrind's per-instruction counts of one function,
attributed through the inline chain of each instruction to the source lines of a chosen frame.

A vector kernel such as the lanes' RK4 group step is one function after inlining, and
callgrind_annotate charges its instructions to the innermost inlined line (mostly the batch
type's operator+ and operator*). This script asks addr2line for every instruction's whole
inline chain and sums the counts by the line of the outermost function (the group step's
statements), by the line of a chosen inlined frame (`--frame evaluate`: its call sites) and by
the callee each of those lines inlined (`KinematicsT::of_body`, the law, ...).

    HSUV_LANES_RUNS=64 valgrind --tool=callgrind --dump-instr=yes --callgrind-out-file=cg.out \\
        build/hsuv_bench --benchmark_filter='BM_LanesFig3Lanes/1' --benchmark_min_time=0.01
    python bench/inline_profile.py build/hsuv_bench cg.out 'step_group<.*avx2' --frame evaluate

Build with -g (CMAKE_CXX_FLAGS_RELEASE="-O3 -DNDEBUG -g") so addr2line has the inline chains.
Benchmarks and profiles are not tests: nothing here asserts.
"""
from __future__ import annotations

import argparse
import collections
import re
import subprocess


def instruction_costs(path: str, function: str) -> dict[int, int]:
    """Self cost (Ir) per instruction address of the functions whose name matches `function`."""
    names: dict[str, str] = {}
    costs: dict[int, int] = collections.defaultdict(int)
    take = False
    address = line = 0
    after_call = False

    def position(token: str, previous: int) -> int:  # callgrind's compressed subpositions
        if token.startswith("0x"):
            return int(token, 16)
        if token[0] in "+-":
            return previous + int(token)
        if token == "*":
            return previous
        return int(token)

    with open(path) as f:
        for raw in f:
            text = raw.rstrip("\n")
            if not text:
                continue
            m = re.match(r"^(c?fn)=\((\d+)\)(?: (.*))?$", text)
            if m:
                kind, index, name = m.groups()
                if name:
                    names[index] = name
                if kind == "fn":
                    take = re.search(function, names.get(index, "")) is not None
                continue
            if text.startswith("calls="):
                after_call = True  # the next cost line is the call's inclusive cost
                continue
            if text[0] in "0123456789+-*":
                tokens = text.split()
                address = position(tokens[0], address)
                if len(tokens) > 1:
                    line = position(tokens[1], line)
                if after_call:
                    after_call = False
                elif take and len(tokens) > 2:
                    costs[address] += int(tokens[2])
    return costs


def inline_chains(binary: str, addresses: list[int]) -> dict[int, list[tuple[str, str]]]:
    """(function, file:line) pairs from the innermost inlined frame out, per address."""
    out = subprocess.run(["addr2line", "-i", "-f", "-C", "-a", "-e", binary],
                         input="\n".join(hex(a) for a in addresses), capture_output=True, text=True,
                         check=True).stdout.splitlines()
    chains: dict[int, list[tuple[str, str]]] = {}
    current, lines = None, []
    for text in out + ["0x0"]:
        if text.startswith("0x"):
            if current is not None:
                chains[current] = [(lines[i], lines[i + 1].split("/")[-1].split(" ")[0])
                                   for i in range(0, len(lines) - 1, 2)]
            current, lines = int(text, 16), []
        elif text:
            lines.append(text)
    return chains


def strip_templates(name: str) -> str:
    out, depth = [], 0
    for ch in name:
        depth += ch == "<"
        if depth == 0:
            out.append(ch)
        depth -= ch == ">" and depth > 0
    return "".join(out)


def short_name(function: str) -> str:
    """Class::function of a demangled name, without return type, templates and arguments."""
    name = strip_templates(function.replace("(anonymous namespace)::", "").replace("operator<", "operator"))
    name = name.split("(")[0].split(" ")[-1]
    return "::".join(name.split("::")[-2:]).removeprefix("hsuv::")


def base_name(function: str) -> str:
    return short_name(function).split("::")[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("binary")
    ap.add_argument("callgrind_out")
    ap.add_argument("function", help="regular expression of the (outermost) function's name")
    ap.add_argument("--frame", default=None, help="an inlined function whose call sites to sum by")
    ap.add_argument("--top", type=int, default=25)
    a = ap.parse_args()

    costs = instruction_costs(a.callgrind_out, a.function)
    total = sum(costs.values())
    if total == 0:
        raise SystemExit(f"no instructions of a function matching {a.function!r} in {a.callgrind_out}")
    chains = inline_chains(a.binary, sorted(costs))
    by_statement: collections.Counter = collections.Counter()
    by_call_site: collections.Counter = collections.Counter()
    by_callee: collections.Counter = collections.Counter()
    for address, cost in costs.items():
        chain = chains.get(address, [])
        if not chain:
            continue
        by_statement[chain[-1][1]] += cost
        if a.frame is None:
            continue
        inside = [i for i, (function, _) in enumerate(chain) if base_name(function) == a.frame]
        if not inside:
            by_call_site[f"(outside {a.frame}) {chain[-1][1]}"] += cost
            continue
        i = inside[-1]
        by_call_site[chain[i][1]] += cost
        if i > 0:
            by_callee[f"{chain[i][1]}  {short_name(chain[i - 1][0])}"] += cost

    print(f"{total:,} instructions in functions matching {a.function!r}")
    for title, counter in (("by statement of the outermost function", by_statement),
                           (f"by line of {a.frame}", by_call_site), (f"by callee inlined into {a.frame}", by_callee)):
        if not counter:
            continue
        print(f"--- {title}")
        for key, cost in counter.most_common(a.top):
            print(f"{100.0 * cost / total:6.2f} %  {key}")


if __name__ == "__main__":
    main()
