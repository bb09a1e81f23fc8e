"""paper-fig2 (continuous adaptive backstepping SMC, wetted-length exit, paper density) as a pure
Python closed loop integrated by SciPy's solve_ivp: an independent reference for hsuv's closed
loop. Plant of reference_plant.py, law of controller_reference.py, reference model of the
scenario; integrated piecewise between the surface events (sigma has kinks there), each piece
ending at the nose or tail event. Never imports hsuv.
"""
from __future__ import annotations

import math

import numpy as np

import controller_reference as cref
import reference_plant as ref

X0 = np.array([20.0, 0.0, 0.0, 0.0, -150.0, 0.0])
T_END = 10.0
GRID = np.linspace(0.0, T_END, 101)


def paper_fig2(method="DOP853", rtol=1e-12, atol=1e-12, grid=GRID):
    """Returns (the public states [v, alpha, omega, theta, x0, y0] on grid, rows; the times of
    the nose and tail events; the number of right-hand-side evaluations)."""
    from scipy.integrate import solve_ivp

    p, env = cref.torpedo_533(), cref.environment()
    pp, penv = ref.torpedo_533(), ref.torpedo_533_environment()
    L, xs = pp["L"], penv["x_s"]
    funcs = [lambda X: X[4] + 0.5 * L * abs(math.cos(X[3])) - xs,   # nose reaches the surface
             lambda X: X[4] - xs,                                     # CB crosses (recorded only)
             lambda X: X[4] - 0.5 * L * abs(math.cos(X[3])) - xs]    # tail leaves
    X = np.concatenate([ref.paper_to_body(X0), [X0[3], X0[2]], np.zeros(5)])
    phase, t, nfev = 0, 0.0, 0
    pieces, event_times = [], []

    def make_rhs(phase):
        def fun(tt, Y):
            Xb = Y[:6]
            x = ref.body_to_paper(Xb)
            z1r, z2r, ph = Y[6], Y[7], Y[8:13]
            thc = 5.0 * cref.DEG * math.sin(2.0 * math.pi * 0.1 * tt)
            z2r_dot = -1.0 * z1r - 0.3 * z2r + 1.0 * thc
            u, _s, _V, rate = cref.absmc_law(x, z1r, z2r, z2r_dot, ph, 5.0, 8.0, 0.01, 0.05, 20.0,
                                             which="water", p=p, env=env, mode="paper")
            u = min(max(u, -p["delta_max"]), p["delta_max"])
            dXb = ref.rhs_body(tt, Xb, u, pp, penv, "wetted_length", "paper", phase=phase)
            return np.concatenate([dXb, [z2r, z2r_dot], rate])
        return fun

    skip = None
    while t < T_END:
        evs = []
        for i in (0, 2):
            if i == skip:
                continue

            def ev(tt, Y, i=i):
                return funcs[i](Y)
            ev.terminal, ev.direction = True, 1.0
            ev.index = i
            evs.append(ev)
        sol = solve_ivp(make_rhs(phase), (t, T_END), X, method=method, rtol=rtol, atol=atol, dense_output=True,
                        events=evs)
        nfev += sol.nfev
        pieces.append((t, float(sol.t[-1]), sol.sol))
        if sol.status != 1:
            break
        cand = [(float(sol.t_events[k][0]), k) for k in range(len(evs)) if len(sol.t_events[k])]
        t_ev, k = min(cand)
        X = np.array(sol.y_events[k][0])
        phase = 1 if evs[k].index == 0 else 2
        skip = evs[k].index
        t = t_ev
        event_times.append(t_ev)
    states = np.empty((len(grid), 6))
    for j, tg in enumerate(grid):
        for (a, b, dense) in pieces:
            if a <= tg <= b:
                states[j] = ref.body_to_paper(dense(tg)[:6])
    return states, event_times, nfev
