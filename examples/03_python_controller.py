"""03: your own controller in Python, run inside the C++ loop (the slow path).

A proportional-derivative law on the reference-model error, with one integrator state to show
how controller states work: evaluate(inp, xc) returns (delta_cmd, xc_dot).
"""
import numpy as np

import hsuv


class PDWithIntegral:
    name = "pd_integral"
    num_states = 1
    state_names = ["integral_e1"]

    def __init__(self, kp=2.0, kd=0.5, ki=0.5):
        self.kp, self.kd, self.ki = kp, kd, ki

    def evaluate(self, inp, xc):
        e1 = inp.x[3] - inp.z1r          # theta - z1r [rad]
        e2 = inp.x[2] - inp.z2r          # omega - z2r [rad/s]
        # delta_e > 0 pitches the nose down (g3 < 0): a positive error asks for positive elevator.
        return self.kp * e1 + self.kd * e2 + self.ki * xc[0], [e1]


scenario = hsuv.load_scenario("paper-fig2")
result = scenario.run(controller=PDWithIntegral())
print(f"{result.label}: {result.verdict} ({result.verdict_reason}); "
      f"max |e1| = {np.degrees(result.metrics['max_e1']):.3f} deg "
      f"(adaptive backstepping SMC: {np.degrees(scenario.run().metrics['max_e1']):.3f} deg)")
