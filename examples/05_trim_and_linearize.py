"""05: trim and linearise across the water exit, and hand the plant to python-control.

A steady climb at 60 degrees is trimmed in the water; the exact linearisation there, half out of
the water and in the air shows how the pitch channel changes through the exit (poles, elevator
authority). python-control then takes the pitch transfer function and checks the trim point.
Needs the control extra: pip install hsuv[control].
"""
import control  # type: ignore[import-untyped]  # python-control ships no type information
import numpy as np

import hsuv

model = hsuv.Model()  # torpedo_533, physical density
op = hsuv.trim(model, flight_path=np.radians(60.0), x0=-100.0)  # deep: 1 s of climb stays submerged
print(op)
if not op.success:
    raise SystemExit(f"no trim: {op.message}")

pitch_states = ["v", "alpha", "omega", "theta"]
for height, label in ((op.x[4], "water"), (0.0, "crossing"), (10.0, "air")):
    x = op.x.copy()
    x[4] = height
    states = pitch_states if label != "crossing" else pitch_states + ["x0"]  # x0 acts in the crossing
    lin = hsuv.linearize(model, x, op.delta_e, states=states, outputs="theta")
    poles = ", ".join(f"{p.real:+.3f}{p.imag:+.3f}j" if p.imag else f"{p.real:+.3f}" for p in lin.poles())
    print(f"{label:9s} sigma={lin.sigma:.2f}  d omega_dot/d delta_e = {lin.B[2, 0]:9.4f} 1/s^2  poles: {poles}")

# python-control: the pitch transfer function in the water and a check of the trim point
water = op.linearize(states=pitch_states, outputs="theta").to_statespace(name="pitch_in_water")
print(f"pitch response to a 1 mrad elevator step after 2 s: "
      f"{float(control.step_response(water, T=np.linspace(0, 2, 201)).outputs[-1]) * 1e-3:.3e} rad")
plant = hsuv.as_iosystem(model)
T = np.linspace(0.0, 1.0, 11)
resp = control.input_output_response(plant, T, np.full_like(T, op.delta_e), op.x)
print(f"held at the trim for 1 s: |theta - theta_trim| <= {np.max(np.abs(resp.states[3] - op.x[3])):.1e} rad")
