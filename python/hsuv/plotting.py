"""Paper-style figures of runs (matplotlib, the optional extra ``hsuv[plot]``).

- ``plot_run(result)``: one run, nine panels like DERIVATION's figures: theta with theta_c and
  the reference-model output z1r; e1; delta_e applied and commanded with the limits; v; alpha;
  the x0-y0 trajectory with the water surface and the CB crossing; omega; sigma; the adaptive
  estimates phihat (or the sliding variable s for laws without estimates). The crossing interval
  (nose reaches the surface .. tail leaves) is shaded in the time panels, the CB crossing dotted.
- ``plot_comparison(results, labels)``: several runs (controllers) of one scenario overlaid.
- ``compare_controllers(...)``: runs them (hsuv.scenario.compare_controllers).

Functions take ``ax=None`` (a new figure) or an array of 9 axes, and return the Figure. Degrees
on the axes by default (``degrees=False``: radians).
"""
from __future__ import annotations

import math

import numpy as np

from .scenario import compare_controllers, controller_model_name  # noqa: F401  (compare_controllers re-exported)

__all__ = ["plot_run", "plot_comparison", "compare_controllers", "save"]

PANELS = ("theta", "e1", "delta_e", "v", "alpha", "trajectory", "omega", "sigma", "phihat")


def _plt():
    try:
        import matplotlib
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'hsuv[plot]' (or pip install matplotlib)") from None
    import matplotlib.pyplot as plt

    return matplotlib, plt


def _axes(ax, n=9):
    _, plt = _plt()
    if ax is None:
        fig, axes = plt.subplots(3, 3, figsize=(16.5, 12.1))
        axes = np.asarray(axes).ravel()
    else:
        axes = np.asarray(ax, dtype=object).ravel()
        if axes.size < n:
            raise ValueError(f"give {n} axes (got {axes.size})")
        fig = axes[0].figure
    return fig, list(axes[:n])


def _event(result, name):
    e = next((e for e in result.events if e.name == name), None)
    return None if e is None else e.t


def _mark_crossing(ax, result):
    t_nose, t_cb, t_tail = (_event(result, n) for n in ("nose_reaches_surface", "cb_crosses_surface",
                                                        "tail_leaves_surface"))
    if t_nose is not None or t_tail is not None:
        a = t_nose if t_nose is not None else t_cb
        b = t_tail if t_tail is not None else result.t[-1]
        if a is not None:
            ax.axvspan(a, b, color="tab:blue", alpha=0.12, lw=0)
    if t_cb is not None:
        ax.axvline(t_cb, color="blue", ls=":", lw=0.9)


def _states(result, prefix="phihat"):
    return [c for c in result.columns if c.startswith(prefix)]


def _style(i):
    styles = [("tab:red", "--"), ("tab:blue", "-"), ("tab:green", "-."), ("tab:purple", ":"), ("tab:orange", "--"),
              ("tab:brown", "-"), ("tab:gray", "-.")]
    return styles[i % len(styles)]


def _draw(axes, results, labels, degrees, first_only_reference=True):
    ang = (180.0 / math.pi) if degrees else 1.0
    unit = "deg" if degrees else "rad"
    a_theta, a_e1, a_de, a_v, a_alpha, a_traj, a_omega, a_sigma, a_phi = axes
    single = len(results) == 1
    ref = results[0]
    a_theta.plot(ref.t, ref.theta_c * ang, color="k", ls=":", lw=1.0, label=r"command $\theta_c$")
    a_theta.plot(ref.t, ref.z1r * ang, color="k", ls="--", lw=1.6, label=r"reference model $z_{1r}$")
    for i, (r, lab) in enumerate(zip(results, labels)):
        color, ls = _style(i)
        tag = "" if single else f" {lab}"
        a_theta.plot(r.t, r.theta * ang, color=color, ls=ls, label=r"$\theta$" + tag)
        a_e1.plot(r.t, r.e1 * ang, color=color, ls=ls, label=r"$e_1$" + tag)
        a_de.plot(r.t, r.delta_e * ang, color=color, ls=ls, label=r"$\delta_e$ applied" + tag)
        if single:
            a_de.plot(r.t, r.delta_e_cmd * ang, color="tab:gray", ls=":", lw=1.0, label=r"$\delta_e$ commanded")
        a_v.plot(r.t, r.v, color=color, ls=ls, label=lab)
        a_alpha.plot(r.t, r.alpha * ang, color=color, ls=ls, label=lab)
        a_omega.plot(r.t, r.omega * ang, color=color, ls=ls, label=lab)
        a_sigma.plot(r.t, r.sigma, color=color, ls=ls, label=lab)
        a_traj.plot(r.y0, r.x0, color=color, ls=ls, label=lab)
        t_cb = _event(r, "cb_crosses_surface")
        if t_cb is not None:
            e = next(e for e in r.events if e.name == "cb_crosses_surface")
            a_traj.plot([e.state[5]], [e.state[4]], marker="o", color=color, ms=6, ls="none",
                        label=f"CB crossing t = {t_cb:.2f} s" if single else ("CB crossing" if i == 0 else None))
        phis = _states(r)
        for j, c in enumerate(phis):
            a_phi.plot(r.t, r[c], color=color, ls=ls, alpha=1.0 if j == len(phis) - 1 else 0.45,
                       label=(rf"$\hat\phi_{{{j + 1}}}$" if len(phis) > 1 else r"$\hat\phi$") + tag)
    if not any(_states(r) for r in results):  # no adaptive law: show the sliding variable instead
        for i, (r, lab) in enumerate(zip(results, labels)):
            color, ls = _style(i)
            a_phi.plot(r.t, r.s, color=color, ls=ls, label=r"$s = c e_1 + e_2$" + ("" if single else f" {lab}"))
    dmax = getattr(ref, "delta_max", None)
    if dmax is not None and np.isfinite(dmax):
        for sgn in (1, -1):
            a_de.axhline(sgn * dmax * ang, color="tab:red", ls="--", lw=0.8,
                         label=rf"$\pm${dmax * ang:.0f} {unit} limit" if sgn > 0 else None)
    x_s = 0.0
    cfg = getattr(ref, "config", None)
    if cfg is not None:
        x_s = cfg.environment.x_s
    a_traj.axhline(x_s, color="blue", lw=1.2, label=f"free surface $x_0$ = {x_s:g}")

    titles = [rf"pitch angle $\theta$ [{unit}] (from vertical)", rf"tracking error $e_1=\theta-z_{{1r}}$ [{unit}]",
              rf"elevator $\delta_e$ [{unit}]", r"speed $v$ [m/s]", rf"angle of attack $\alpha$ [{unit}]",
              r"trajectory: $x_0$ (vertical, up) vs $y_0$ [m]", rf"pitch rate $\omega_z$ [{unit}/s]",
              r"submerged fraction $\sigma$",
              r"adaptive estimates $\hat\phi$ [rad/s$^2$]" if any(_states(r) for r in results)
              else r"sliding variable $s$ [rad/s] (no adaptive estimates)"]
    for ax, title in zip(axes, titles):
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.35)
        if ax is a_traj:
            ax.set_xlabel(r"$y_0$ [m]  (axes not to scale)")
            ax.set_ylabel(r"$x_0$ [m]")
        else:
            ax.set_xlabel("t [s]")
            for r in results[:1]:
                _mark_crossing(ax, r)
    for ax in (a_theta, a_e1, a_de, a_traj, a_phi):
        ax.legend(fontsize=7, loc="best")
    if not single:
        a_v.legend(fontsize=7, loc="best")


def _verdict_line(results, labels) -> str:
    """The verdicts first: "TUMBLED: max |theta - theta_c| = 109.5 deg > 45 deg" (one run) or
    "smc: tracked; pid: LOST_TRACKING" (several); "" for runs without a verdict."""
    judged = [(lab, r) for r, lab in zip(results, labels) if getattr(r, "verdict", None) is not None]
    if not judged:
        return ""
    shout = lambda r: r.verdict if r.success else r.verdict.upper()  # noqa: E731
    if len(results) == 1:
        return f"{shout(judged[0][1])}: {judged[0][1].verdict_reason}"
    return "; ".join(f"{lab}: {shout(r)}" for lab, r in judged)


def _suptitle(fig, results, labels, what):
    r = results[0]
    scen = getattr(r, "scenario", None)
    name = scen.name if scen is not None else "run"
    t_cb = _event(r, "cb_crosses_surface")
    verdicts = _verdict_line(results, labels)
    lines = ([verdicts] if verdicts else []) + [f"hsuv {name}: {what}"]
    if scen is not None and scen.description:
        desc = scen.description
        lines.append(desc if len(desc) < 140 else desc[:137] + "...")
    if t_cb is not None:
        lines.append(f"(centre of buoyancy crosses the surface at t = {t_cb:.2f} s: dotted blue line; "
                     "shaded: nose at the surface .. tail out)")
    fig.suptitle("\n".join(lines), fontsize=11)


def plot_run(result, ax=None, degrees: bool = True, title: str | None = None):
    """The paper-style nine-panel figure of one run (a RunResult or closed-loop Trajectory).
    ax: None (new figure) or 9 axes. Returns the Figure."""
    fig, axes = _axes(ax)
    label = getattr(result, "label", "run")
    _draw(axes, [result], [label], degrees)
    if ax is None:
        if title is None:
            k = getattr(getattr(result, "config", None), "controller", None)
            law = getattr(result, "controller_name", None)
            if k is not None and law == k.kind.name:  # the scenario's own law
                what = f"{law} (controller model '{controller_model_name(result.config)}')"
            else:  # a law of the caller's (a Python controller): its own name
                what = law or label
            _suptitle(fig, [result], [label], what)
        else:
            fig.suptitle(title)
        fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def plot_comparison(results, labels=None, ax=None, degrees: bool = True, title: str | None = None):
    """Several runs overlaid (e.g. controllers on one scenario). results: a dict {label: run}
    (compare_controllers' output) or a list with ``labels``. Returns the Figure."""
    if isinstance(results, dict):
        labels = list(results) if labels is None else list(labels)
        results = list(results.values())
    else:
        results = list(results)
        labels = [getattr(r, "label", f"run {i}") for i, r in enumerate(results)] if labels is None else list(labels)
    if not results or len(labels) != len(results):
        raise ValueError("give at least one result and one label per result")
    fig, axes = _axes(ax)
    _draw(axes, results, labels, degrees)
    if ax is None:
        if title is None:
            _suptitle(fig, results, labels, "comparison of " + ", ".join(labels))
        else:
            fig.suptitle(title)
        fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def save(fig, path, dpi: int = 100) -> None:
    """Write a figure (format from the file name) and close it."""
    _, plt = _plt()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
