"""01: the plant alone through the water exit (eq. 1 with the wetted-length exit model).

A torpedo-class body rises nearly vertically from 20 m with a fixed elevator; DOPRI5 locates the
three surface events on its dense output. Units: SI, radians (degrees only in the printout).
Mirrors examples/01_open_loop_exit.cpp.
"""
import numpy as np

import hsuv

model = hsuv.Model(hsuv.presets.torpedo_533(), density="physical")
x0 = [20.0, 0.0, 0.0, np.radians(3.0), -20.0, 0.0]        # v, alpha, omega, theta, x0, y0
traj = hsuv.simulate(model, x0, t_end=3.0, elevator=np.radians(1.0), integrator="dopri5", rtol=1e-10, atol=1e-10)

for ev in traj.events:
    print(f"{ev.name:22s} t = {ev.t:.6f} s   v = {ev.state[0]:.2f} m/s")
f3, g3 = model.f3_g3(0.0, x0)
print(f"at t = 0: omega_dot = f3 + g3 delta_e with f3 = {f3:.4g} rad/s^2, g3 = {g3:.4g} rad/s^2/rad")
print(f"final: v = {traj.v[-1]:.2f} m/s, theta = {np.degrees(traj.theta[-1]):.2f} deg, sigma = {traj.sigma[-1]:g}")
