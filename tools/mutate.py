#!/usr/bin/env python3
"""Mutation check: does the test suite notice small deliberate faults in the code?

Each entry of the catalogue (tools/mutations.toml) names a file, an exact code snippet and its
replacement: a sign, a coefficient in the 3rd digit, a comparison, a clip, a loop bound. The
snippet is located by its text, not by a line number, so the catalogue survives refactors; a
snippet that matches no place or more than one place is reported and the mutation is skipped
(make the snippet longer until it is unique).

One mutation at a time is applied to a scratch copy of the repository (build-mutants/src;
the working tree is never modified), the C++ test binary is rebuilt incrementally in one
persistent build directory (build-mutants/build; a Python mutation needs no rebuild), and the
area's test selection runs with a timeout. A mutation is *killed* if the tests fail (or hang:
a timeout counts as killed and is noted), *survived* if they pass. A mutation that does not
compile is reported as invalid and left out of the rate.

    python tools/mutate.py --list                   # the catalogue, per area
    python tools/mutate.py --check                  # every anchor matches exactly once?
    python tools/mutate.py                          # run everything, report per area
    python tools/mutate.py --area integrators       # one area (repeatable)
    python tools/mutate.py --id dopri5-scale-max    # single mutations (repeatable)
    python tools/mutate.py --survivors              # rerun the survivors of the last run
    python tools/mutate.py --pending                # only what has no result yet
    python tools/mutate.py --report                 # the report of the results so far

The report (markdown) goes to build-mutants/report.md and to stdout; the results of every
mutation to build-mutants/results.json (merged across partial runs, so --area / --id runs
update one table). Run it at low priority on a shared machine: nice -n 19 python tools/mutate.py.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib  # type: ignore

ROOT = Path(__file__).resolve().parent.parent
CATALOGUE = ROOT / "tools" / "mutations.toml"
WORK = ROOT / "build-mutants"
SCRATCH = WORK / "src"
BUILD = WORK / "build"
RESULTS = WORK / "results.json"
REPORT = WORK / "report.md"
# What the scratch copy mirrors (the tests read docs/ and examples/ too).
MIRRORED = ("CMakeLists.txt", "pyproject.toml", "README.md", "cmake", "cpp", "python", "tests", "docs", "examples")
SKIP_NAMES = {"__pycache__", ".pytest_cache"}


# ------------------------------------------------------------------------------------------------
# catalogue
def load_catalogue(path: Path = CATALOGUE):
    with open(path, "rb") as f:
        data = tomllib.load(f)
    areas = data.get("area", {})
    muts = data.get("mutation", [])
    seen = set()
    for m in muts:
        for key in ("id", "area", "file", "find", "replace"):
            if key not in m:
                raise SystemExit(f"{path.name}: a mutation lacks {key!r}: {m}")
        if m["id"] in seen:
            raise SystemExit(f"{path.name}: duplicate id {m['id']!r}")
        seen.add(m["id"])
        if m["area"] not in areas:
            raise SystemExit(f"{path.name}: mutation {m['id']!r} names unknown area {m['area']!r}")
        if m["find"] == m["replace"]:
            raise SystemExit(f"{path.name}: mutation {m['id']!r} replaces its snippet by itself")
    for name, a in areas.items():
        kinds = {kind_of(m) for m in muts if m["area"] == name}
        if "cpp" in kinds and not a.get("gtest"):
            raise SystemExit(f"{path.name}: area {name!r} has C++ mutations but no gtest selection")
        if "python" in kinds and not a.get("pytest"):
            raise SystemExit(f"{path.name}: area {name!r} has Python mutations but no pytest selection")
    return areas, muts


def anchor_count(text: str, snippet: str) -> int:
    return text.count(snippet)


def check_anchors(muts, root: Path):
    """[(mutation, count)] for every mutation whose snippet does not occur exactly once."""
    bad = []
    for m in muts:
        p = root / m["file"]
        n = anchor_count(p.read_text(), m["find"]) if p.is_file() else -1
        if n != 1:
            bad.append((m, n))
    return bad


# ------------------------------------------------------------------------------------------------
# scratch copy
def sync_scratch():
    """Makes SCRATCH a copy of the working tree's sources. A file is written only if its
    content differs (a fresh mtime then makes the build see it), so an unchanged tree rebuilds
    nothing and a scratch file left mutated by a killed run is put right."""
    SCRATCH.mkdir(parents=True, exist_ok=True)
    wanted = set()
    for top in MIRRORED:
        src = ROOT / top
        if src.is_file():
            files = [src]
        elif src.is_dir():
            files = [p for p in src.rglob("*") if p.is_file() and not (SKIP_NAMES & set(p.relative_to(ROOT).parts))
                     and p.suffix not in (".so", ".pyc")]
        else:
            continue
        for p in files:
            rel = p.relative_to(ROOT)
            wanted.add(rel)
            dst = SCRATCH / rel
            data = p.read_bytes()
            if rel == Path("CMakeLists.txt") and AREA_TARGETS:
                data += AREA_TARGETS.encode()
            if not dst.is_file() or dst.read_bytes() != data:
                dst.parent.mkdir(parents=True, exist_ok=True)
                dst.write_bytes(data)
    for top in MIRRORED:
        d = SCRATCH / top
        if d.is_dir():
            for p in d.rglob("*"):
                if p.is_file() and p.relative_to(SCRATCH) not in wanted and p.suffix not in (".so", ".pyc") \
                        and not (SKIP_NAMES & set(p.relative_to(SCRATCH).parts)):
                    p.unlink()


AREA_TARGETS = ""  # set by main(): the CMake block of the per-area test executables


def area_targets_block(areas) -> str:
    """One gtest executable per area that lists gtest_files (mut_<area>): a header mutation then
    recompiles the library and that area's tests only, not every test file."""
    lines = ["", "# --- appended by tools/mutate.py in its scratch copy: one test executable per area ---",
             "if(HSUV_BUILD_TESTS)"]
    for name, a in areas.items():
        files = a.get("gtest_files")
        if not files:
            continue
        srcs = " ".join("${CMAKE_CURRENT_SOURCE_DIR}/" + f for f in files + a.get("core_sources", []))
        # core_sources: the library sources the tests need, compiled into the executable instead
        # of linking hsuv_core (a header mutation then skips the library's other, slow sources)
        libs = "Eigen3::Eigen Threads::Threads" if a.get("core_sources") else "hsuv_core"
        lines += [f"  add_executable(mut_{name} {srcs})",
                  f"  target_include_directories(mut_{name} PRIVATE ${{CMAKE_CURRENT_SOURCE_DIR}}/cpp/include)",
                  f"  target_link_libraries(mut_{name} PRIVATE {libs} GTest::gtest GTest::gtest_main)",
                  f"  target_compile_definitions(mut_{name} PRIVATE "
                  'HSUV_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")']
    lines.append("endif()")
    return "\n".join(lines) + "\n"


def test_target(area: dict, name: str) -> str:
    return f"mut_{name}" if area.get("gtest_files") else "hsuv_tests"


def run(cmd, timeout=None, cwd=None, env=None):
    """(returncode or 'timeout', combined output); the whole process group is ended on timeout."""
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True, text=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        return proc.returncode, out
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        return "timeout", out
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise


def configure(jobs: int, cxx_flags: str):
    if (BUILD / "CMakeCache.txt").is_file():  # regenerate (the per-area targets may have changed)
        rc, out = run(["cmake", "-S", str(SCRATCH), "-B", str(BUILD)])
        if rc != 0:
            raise SystemExit("cmake configure failed:\n" + out[-4000:])
        return
    import pybind11  # the extension for the Python tests is built from the same tree
    cmd = ["cmake", "-S", str(SCRATCH), "-B", str(BUILD), "-DCMAKE_BUILD_TYPE=Release", "-DHSUV_BUILD_TESTS=ON",
           "-DHSUV_BUILD_PYTHON=ON", f"-Dpybind11_DIR={pybind11.get_cmake_dir()}",
           f"-DCMAKE_CXX_FLAGS_RELEASE={cxx_flags}",
           f"-DPython_EXECUTABLE={sys.executable}"]
    rc, out = run(cmd)
    if rc != 0:
        raise SystemExit("cmake configure failed:\n" + out[-4000:])


def build(target: str, jobs: int, timeout: float):
    return run(["cmake", "--build", str(BUILD), "--target", target, "-j", str(jobs)], timeout=timeout)


def install_extension():
    """Puts the freshly built (unmutated) extension next to the scratch Python package."""
    built = sorted(BUILD.glob("_core*.so"))
    if not built:
        raise SystemExit("the extension _core was not built")
    dst = SCRATCH / "python" / "hsuv" / built[0].name
    for old in (SCRATCH / "python" / "hsuv").glob("_core*.so"):
        old.unlink()
    shutil.copy2(built[0], dst)


def python_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SCRATCH / "python") + os.pathsep + str(SCRATCH / "tests" / "python")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    return env


def check_python_import():
    rc, out = run([sys.executable, "-c", "import hsuv, os; print(os.path.realpath(hsuv.__file__))"],
                  env=python_env(), cwd=SCRATCH)
    where = out.strip().splitlines()[-1] if out.strip() else ""
    if rc != 0 or not where.startswith(str(SCRATCH.resolve())):
        raise SystemExit("the Python tests would not import the scratch copy of hsuv (got "
                         f"{where or out!r}): run with an interpreter where hsuv is not installed in editable "
                         "mode (a plain install or none; PYTHONPATH must win)")


# ------------------------------------------------------------------------------------------------
# one mutation
def kind_of(m) -> str:
    return "python" if m["file"].endswith(".py") else "cpp"


def gtest_command(area: dict):
    cmd = [str(BUILD / test_target(area, area["name"])), "--gtest_brief=1", "--gtest_fail_fast"]
    if area.get("gtest"):
        cmd.append("--gtest_filter=" + area["gtest"])
    return cmd


def pytest_command(files, k=None):
    return [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *files] + (["-k", k] if k else [])


def selections(area: dict, kind: str):
    """The test commands of an area for a mutation of this kind ([(kind, cmd)]): a C++ mutation
    runs the gtest selection (and the area's pytest files too if it lists cpp_pytest: then the
    extension is rebuilt with the mutation); a Python mutation runs the pytest selection."""
    if kind == "cpp":
        out = [("cpp", gtest_command(area))]
        if area.get("cpp_pytest"):
            out.append(("python", pytest_command(area["cpp_pytest"])))
        return out
    return [("python", pytest_command(area.get("pytest", []), area.get("pytest_k")))]


def apply_and_test(m, area, jobs, build_timeout, test_timeout):
    path = SCRATCH / m["file"]
    original = path.read_text()
    n = anchor_count(original, m["find"])
    if n != 1:
        return {"outcome": "anchor", "detail": f"snippet matches {n} times"}
    kind = kind_of(m)
    t0 = time.monotonic()
    rc, out, which = 0, "", kind
    try:
        path.write_text(original.replace(m["find"], m["replace"], 1))
        if kind == "cpp":
            targets = [test_target(area, area["name"])] + (["_core"] if area.get("cpp_pytest") else [])
            for target in targets:
                brc, bout = build(target, jobs, build_timeout)
                if brc == "timeout":
                    return {"outcome": "invalid", "detail": "build timed out", "seconds": time.monotonic() - t0}
                if brc != 0:
                    return {"outcome": "invalid", "detail": "does not compile: " + _tail(bout),
                            "seconds": time.monotonic() - t0}
            if area.get("cpp_pytest"):
                install_extension()
        for which, cmd in selections(area, kind):
            rc, out = run(cmd, timeout=m.get("timeout", test_timeout), cwd=SCRATCH,
                          env=python_env() if which == "python" else None)
            if rc != 0:
                break
    finally:
        path.write_text(original)  # restored even on Ctrl-C (KeyboardInterrupt passes through here)
    secs = time.monotonic() - t0
    if rc == "timeout":
        return {"outcome": "killed", "detail": "timeout (a hang counts as killed)", "seconds": secs}
    if rc == 0:
        return {"outcome": "survived", "detail": "", "seconds": secs}
    return {"outcome": "killed", "detail": _failed_tests(out, which), "seconds": secs}


def _tail(out, n=6):
    lines = [l for l in out.splitlines() if "error" in l.lower()] or out.splitlines()
    return " | ".join(lines[:n])[:600]


def _failed_tests(out, kind):
    if kind == "cpp":
        names = [l.split("]", 1)[1].strip().split(" ")[0] for l in out.splitlines() if l.startswith("[  FAILED  ]")]
    else:
        names = [l.split(" ", 1)[1].split(" - ")[0] for l in out.splitlines() if l.startswith("FAILED ")]
    if not names and kind == "cpp" and ("Segmentation" in out or "Aborted" in out):
        names = ["crash"]
    return ", ".join(dict.fromkeys(names))[:300] or _tail(out, 3)


# ------------------------------------------------------------------------------------------------
# report
def report(areas, muts, results) -> str:
    order = list(areas)
    lines = [f"# Mutation check ({_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC)", "",
             "| area | mutations | killed | survived | invalid | kill rate |", "|---|---|---|---|---|---|"]
    tot = {"killed": 0, "survived": 0, "invalid": 0, "n": 0}
    for a in order:
        rs = [results[m["id"]] for m in muts if m["area"] == a and m["id"] in results]
        k = sum(r["outcome"] == "killed" for r in rs)
        s = sum(r["outcome"] == "survived" for r in rs)
        inv = sum(r["outcome"] in ("invalid", "anchor") for r in rs)
        n = sum(m["area"] == a for m in muts)
        tot["killed"] += k
        tot["survived"] += s
        tot["invalid"] += inv
        tot["n"] += n
        rate = f"{100.0 * k / (k + s):.1f} %" if k + s else "-"
        missing = n - len(rs)
        lines.append(f"| {a} | {n}{f' ({missing} not run)' if missing else ''} | {k} | {s} | {inv} | {rate} |")
    k, s = tot["killed"], tot["survived"]
    lines.append(f"| **all** | {tot['n']} | {k} | {s} | {tot['invalid']} | "
                 f"{f'{100.0 * k / (k + s):.1f} %' if k + s else '-'} |")
    surv = [m for m in muts if results.get(m["id"], {}).get("outcome") == "survived"]
    lines += ["", "## Surviving mutations", ""]
    if not surv:
        lines.append("None.")
    for m in surv:
        why = m.get("equivalent")
        lines.append(f"- `{m['id']}` ({m['area']}, {m['file']}): `{_one_line(m['find'])}` -> "
                     f"`{_one_line(m['replace'])}`" + (f" -- equivalent: {why}" if why else " -- NOT KILLED"))
    odd = [m for m in muts if results.get(m["id"], {}).get("outcome") in ("invalid", "anchor")]
    if odd:
        lines += ["", "## Invalid (not compiled or anchor not unique; not counted)", ""]
        lines += [f"- `{m['id']}`: {results[m['id']]['detail']}" for m in odd]
    hangs = [m for m in muts if "timeout" in results.get(m["id"], {}).get("detail", "")
             and results[m["id"]]["outcome"] == "killed"]
    if hangs:
        lines += ["", "## Killed by the timeout (the tests hung)", ""]
        lines += [f"- `{m['id']}`" for m in hangs]
    lines += ["", "## All mutations", "", "| id | area | outcome | seconds | failing tests |", "|---|---|---|---|---|"]
    for m in muts:
        r = results.get(m["id"])
        if r:
            lines.append(f"| {m['id']} | {m['area']} | {r['outcome']} | {r.get('seconds', 0):.0f} | "
                         f"{r['detail'].replace('|', '/')[:160]} |")
    return "\n".join(lines) + "\n"


def _one_line(s, n=90):
    s = " ".join(s.split())
    return s if len(s) <= n else s[: n - 3] + "..."


# ------------------------------------------------------------------------------------------------
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--list", action="store_true", help="print the catalogue and exit")
    ap.add_argument("--check", action="store_true", help="check every anchor matches exactly once and exit")
    ap.add_argument("--report", action="store_true", help="write the report of the results so far and exit")
    ap.add_argument("--area", action="append", default=[], help="run this area only (repeatable)")
    ap.add_argument("--id", action="append", default=[], help="run this mutation only (repeatable)")
    ap.add_argument("--survivors", action="store_true", help="rerun the mutations that survived the last run")
    ap.add_argument("--pending", action="store_true", help="only mutations without a result yet")
    ap.add_argument("--jobs", type=int, default=2, help="build jobs (default 2)")
    ap.add_argument("--test-timeout", type=float, default=300.0, help="seconds per test run (default 300)")
    ap.add_argument("--build-timeout", type=float, default=1200.0, help="seconds per rebuild (default 1200)")
    ap.add_argument("--cxx-flags", default="-O1 -DNDEBUG",
                    help="optimisation flags of the mutation build (default -O1 -DNDEBUG: it compiles several "
                         "times faster than -O3; set when build-mutants/build is first configured)")
    ap.add_argument("--gtest-filter", metavar="FILTER",
                    help="run this gtest filter instead of the areas' selections (does a given test kill a "
                         "mutation on its own?); results go to build-mutants/results-filter.json, not the main table")
    ap.add_argument("--fresh", action="store_true", help="forget the results of earlier runs")
    args = ap.parse_args(argv)

    areas, muts = load_catalogue()
    for name, a in areas.items():
        a["name"] = name
    global RESULTS, REPORT, AREA_TARGETS
    AREA_TARGETS = area_targets_block(areas)
    if args.gtest_filter:
        areas = {name: {**a, "gtest": args.gtest_filter, "cpp_pytest": []} for name, a in areas.items()}
        RESULTS, REPORT = WORK / "results-filter.json", WORK / "report-filter.md"
    if args.list:
        for a in areas:
            ms = [m for m in muts if m["area"] == a]
            print(f"{a} ({len(ms)}): {areas[a].get('about', '')}")
            for m in ms:
                print(f"  {m['id']:<34} {m['file']}: {_one_line(m['find'], 50)} -> {_one_line(m['replace'], 50)}")
        print(f"{len(muts)} mutations in {len(areas)} areas")
        return 0
    bad = check_anchors(muts, ROOT)
    for m, n in bad:
        print(f"anchor of {m['id']!r} in {m['file']} matches {n if n >= 0 else 'no file'} times "
              f"(needs exactly 1): {_one_line(m['find'])}", file=sys.stderr)
    if args.check:
        print(f"{len(muts) - len(bad)} of {len(muts)} anchors unique")
        return 1 if bad else 0

    results = {} if args.fresh or not RESULTS.is_file() else json.loads(RESULTS.read_text())
    if args.report:
        text = report(areas, muts, results)
        REPORT.write_text(text)
        print(text)
        return 0
    chosen = muts
    if args.area:
        unknown = set(args.area) - set(areas)
        if unknown:
            raise SystemExit(f"unknown area(s) {sorted(unknown)}; the areas: {', '.join(areas)}")
        chosen = [m for m in chosen if m["area"] in args.area]
    if args.id:
        unknown = set(args.id) - {m["id"] for m in muts}
        if unknown:
            raise SystemExit(f"unknown mutation id(s) {sorted(unknown)}")
        chosen = [m for m in chosen if m["id"] in args.id]
    if args.survivors:
        chosen = [m for m in chosen if results.get(m["id"], {}).get("outcome") == "survived"]
    if args.pending:
        chosen = [m for m in chosen if m["id"] not in results]
    bad_ids = {m["id"] for m, _ in bad}
    for m in chosen:
        if m["id"] in bad_ids:
            results[m["id"]] = {"outcome": "anchor", "detail": "snippet does not match exactly once", "seconds": 0}
    chosen = [m for m in chosen if m["id"] not in bad_ids]
    # Python first (no rebuild), then C++ sources before headers (a header recompiles most of
    # the tree), grouped by file.
    chosen.sort(key=lambda m: (kind_of(m) == "cpp", m["file"].endswith(".hpp"), m["file"]))

    WORK.mkdir(exist_ok=True)
    sync_scratch()
    configure(args.jobs, args.cxx_flags)
    print("building the unmutated tree ...", flush=True)
    need_python = any(kind_of(m) == "python" or areas[m["area"]].get("cpp_pytest") for m in chosen)
    cpp_targets = list(dict.fromkeys(test_target(areas[m["area"]], m["area"]) for m in chosen if kind_of(m) == "cpp"))
    for target in cpp_targets + (["_core"] if need_python else []):
        rc, out = build(target, args.jobs, args.build_timeout)
        if rc != 0:
            raise SystemExit(f"the unmutated tree does not build ({target}):\n{out[-4000:]}")
    if need_python:
        install_extension()
        check_python_import()
    # The baseline: every selection must pass unmutated, or a "kill" means nothing.
    for kind, cmd in dict.fromkeys((k, tuple(c)) for m in chosen
                                   for k, c in selections(areas[m["area"]], kind_of(m))):
        rc, out = run(list(cmd), timeout=args.test_timeout * 2, cwd=SCRATCH,
                      env=python_env() if kind == "python" else None)
        if rc != 0:
            raise SystemExit(f"the tests fail without any mutation ({' '.join(cmd)}):\n{out[-3000:]}")
    print(f"baseline green; {len(chosen)} mutations", flush=True)

    extension_mutated = False
    try:
        for i, m in enumerate(chosen, 1):
            if kind_of(m) == "python" and extension_mutated:  # the extension of the unmutated tree again
                build("_core", args.jobs, args.build_timeout)
                install_extension()
                extension_mutated = False
            r = apply_and_test(m, areas[m["area"]], args.jobs, args.build_timeout, args.test_timeout)
            extension_mutated |= kind_of(m) == "cpp" and bool(areas[m["area"]].get("cpp_pytest"))
            results[m["id"]] = r
            RESULTS.write_text(json.dumps(results, indent=1, sort_keys=True))
            print(f"[{i}/{len(chosen)}] {m['id']:<34} {r['outcome']:<8} {r.get('seconds', 0):5.0f} s  "
                  f"{r['detail'][:100]}", flush=True)
    except KeyboardInterrupt:
        print("interrupted: the scratch file was restored; results so far are kept", file=sys.stderr)
    text = report(areas, muts, results)
    REPORT.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
