"""02: the paper's Fig. 2 scenario (adaptive backstepping SMC through the exit) and its metrics.

The same as `hsuv run paper-fig2`; the scenario file is python/hsuv/scenarios/paper-fig2.toml.
Mirrors examples/02_paper_fig2.cpp.
"""
import numpy as np

import hsuv

scenario = hsuv.load_scenario("paper-fig2")
result = scenario.run()                      # RK4, dt = 1 ms, control held over each step
m = result.metrics
print(f"verdict: {result.verdict} ({result.verdict_reason})")
print(f"max |e1| = {np.degrees(m['max_e1']):.4f} deg, CB crossing at t = {m['exit_time']:.3f} s, "
      f"v = {m['exit_speed']:.2f} m/s, max |delta_e| = {np.degrees(m['max_delta']):.2f} deg")

# The same scenario in physical density with a controller that knows the medium it is in:
physical = hsuv.load_scenario("paper-fig2", overrides=["model.density=physical", "controller.model=scheduled"])
mp = physical.run().metrics
print(f"physical density: max |e1| = {np.degrees(mp['max_e1']):.4f} deg, "
      f"max |delta_e| = {np.degrees(mp['max_delta']):.1f} deg (elevator authority falls ~480x in air)")
