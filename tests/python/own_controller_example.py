"""Controllers written in Python for the tests of Monte Carlo runs of one's own controller
(test_own_controller.py): importable by the worker processes and by ``hsuv sweep --controller
own_controller_example:make_pid`` (with this directory on PYTHONPATH).

Each is written from the laws' equations (docs/controllers.md), not from hsuv's C++ code."""
import math

import numpy as np


class PythonPid:
    """delta = kp e1 + ki I + kd e2,  I_dot = e1 + k_aw (sat(delta) - delta) / ki."""

    num_states = 1
    state_names = ["integral_e1"]

    def __init__(self, kp, ki, kd, k_aw, delta_max, name="python_pid"):
        self.kp, self.ki, self.kd, self.k_aw, self.delta_max = kp, ki, kd, k_aw, delta_max
        self.name = name

    def evaluate(self, inp, xc):
        e1, e2 = inp.x[3] - inp.z1r, inp.x[2] - inp.z2r
        delta = self.kp * e1 + self.ki * xc[0] + self.kd * e2
        excess = min(max(delta, -self.delta_max), self.delta_max) - delta
        return delta, np.array([e1 + (self.k_aw * excess / self.ki if self.ki > 0.0 else 0.0)])


def make_pid(config):
    """A factory: the PID with the gains of the run's [controller] settings (config.controller.pid)."""
    g = config.controller.pid
    return PythonPid(g.kp, g.ki, g.kd, g.k_aw, g.delta_max)


class PythonFeedbackLinearization:
    """g3h delta = z2r_dot - f3h - kd e2 - kp e1 on a nominal model (f3h, g3h: Model.f3_g3)."""

    name = "python_fl"

    def __init__(self, model, kp=40.0, kd=13.0):
        self.model, self.kp, self.kd = model, kp, kd

    def evaluate(self, inp, xc):
        x = np.asarray(inp.x)
        e1, e2 = x[3] - inp.z1r, x[2] - inp.z2r
        f3h, g3h = self.model.f3_g3(inp.t, x)
        return (inp.z2r_dot - f3h - self.kd * e2 - self.kp * e1) / g3h


def make_feedback_linearization(config):
    """A factory: feedback linearisation on the run's nominal model, gains of the run's config."""
    from hsuv.own_controller import nominal_model

    g = config.controller.feedback_linearization
    return PythonFeedbackLinearization(nominal_model(config), g.kp, g.kd)


class Counting:
    """A proportional law that counts its calls in the object: state a run must not pass on."""

    name = "counting"

    def __init__(self):
        self.calls = 0

    def evaluate(self, inp, xc):
        self.calls += 1
        return 2.0 * (inp.x[3] - inp.z1r) + 0.5 * (inp.x[2] - inp.z2r)


class FailsAfter:
    """Raises once t passes t_fail when the run's sampled x0.v is above v_limit (some runs only)."""

    name = "fails_after"

    def __init__(self, v_limit, t_fail=0.05):
        self.v_limit, self.t_fail = v_limit, t_fail

    def evaluate(self, inp, xc):
        if inp.t > self.t_fail and self.v0 > self.v_limit:
            raise ZeroDivisionError("the law divided by zero")
        return 2.0 * (inp.x[3] - inp.z1r) + 0.5 * (inp.x[2] - inp.z2r)


def make_fails_after(v_limit, config):
    """A factory once v_limit is bound (functools.partial(make_fails_after, v_limit) pickles)."""
    law = FailsAfter(v_limit)
    law.v0 = config.x0[0]
    return law


class ReturnsNaN:
    """A command of NaN after t_nan."""

    name = "returns_nan"

    def __init__(self, t_nan=0.05):
        self.t_nan = t_nan

    def evaluate(self, inp, xc):
        return math.nan if inp.t > self.t_nan else 0.0


def make_returns_nan(config):
    return ReturnsNaN()
