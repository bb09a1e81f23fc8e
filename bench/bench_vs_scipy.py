"""hsuv against scipy.integrate.solve_ivp with a Python right-hand side, at equal accuracy.

An open-loop run of torpedo_533 through the water exit (x = [20, 0, 0, 0.05, -20, 0], elevator
0.02 rad, 3 s). The reference is the independent NumPy plant of tests/python/reference_plant.py
integrated by DOP853 at rtol = atol = 1e-12, piecewise between the surface events. Each solver
runs at rtol 1e-6 and 1e-8; we report wall time (best of several), right-hand-side evaluations
and the achieved max state error on a common grid. A benchmark reports; it asserts nothing.

    python bench/bench_vs_scipy.py [--repeat 5] [--markdown]
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests" / "python"))
import reference_plant as ref  # noqa: E402

import hsuv  # noqa: E402

X0 = np.array([20.0, 0.0, 0.0, 0.05, -20.0, 0.0])
T_END = 3.0
GRID = np.linspace(0.0, T_END, 301)


def best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args(argv)

    p, env = ref.torpedo_533(), ref.torpedo_533_environment()
    reference = ref.simulate(p, env, X0, T_END, elevator=0.02, t_eval=GRID, rtol=1e-12, atol=1e-12)
    y_ref = reference.x
    model = hsuv.Model(hsuv.presets.torpedo_533(), density="physical")

    rows = []
    for tol in (1e-6, 1e-8):
        t_h, tr = best_of(lambda: hsuv.simulate(model, X0, T_END, elevator=0.02, integrator="dopri5",
                                                rtol=tol, atol=tol, t_eval=GRID), args.repeat)
        err_h = np.abs(np.column_stack([tr[c] for c in ("v", "alpha", "omega", "theta", "x0", "y0")]) - y_ref).max()
        t_s, rs = best_of(lambda: ref.simulate(p, env, X0, T_END, elevator=0.02, t_eval=GRID, rtol=tol, atol=tol,
                                               method="RK45"), max(1, args.repeat // 2))
        err_s = np.abs(rs.x - y_ref).max()
        nfev_s = rs.nfev
        rows.append((tol, t_h * 1e3, tr.n_rhs, err_h, t_s * 1e3, nfev_s, err_s, t_s / t_h))

    head = ("rtol", "hsuv dopri5 [ms]", "hsuv RHS", "hsuv error", "solve_ivp RK45 [ms]", "scipy RHS",
            "scipy error", "speed-up")
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in rows:
            print(f"| {r[0]:.0e} | {r[1]:.3f} | {r[2]} | {r[3]:.1e} | {r[4]:.1f} | {r[5]} | {r[6]:.1e} | {r[7]:.0f}x |")
    else:
        for r in rows:
            print(dict(zip(head, r)))


if __name__ == "__main__":
    main()
