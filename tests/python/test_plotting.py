"""Paper-style figures (python/hsuv/plotting.py): non-empty PNGs with the expected line labels."""
import pytest

mpl = pytest.importorskip("matplotlib")
mpl.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hsuv import plotting  # noqa: E402
from hsuv.scenario import compare_controllers, load_scenario  # noqa: E402


def _labels(fig):
    return {line.get_label() for ax in fig.axes for line in ax.get_lines()}


@pytest.fixture(scope="module")
def fig2():
    return load_scenario("paper-fig2").run()


def test_plot_run(fig2, tmp_path):
    fig = plotting.plot_run(fig2)
    assert len(fig.axes) == 9
    labels = _labels(fig)
    for expected in (r"command $\theta_c$", r"reference model $z_{1r}$", r"$\theta$", r"$e_1$",
                     r"$\delta_e$ applied", r"$\delta_e$ commanded", r"$\hat\phi_{5}$"):
        assert expected in labels, expected
    assert any(lab.startswith("CB crossing t = 5.0") for lab in labels)
    assert any(lab.startswith("free surface") for lab in labels)
    # the crossing interval is shaded in the time panels (a patch on each of the 8 time axes)
    assert sum(1 for ax in fig.axes if ax.patches) == 8
    path = tmp_path / "fig2.png"
    plotting.save(fig, path)
    assert path.stat().st_size > 20_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_run_into_given_axes_radians(fig2):
    fig, axes = plt.subplots(3, 3)
    out = plotting.plot_run(fig2, ax=axes, degrees=False)
    assert out is fig
    assert "[rad]" in axes[0, 0].get_title()
    with pytest.raises(ValueError, match="9 axes"):
        plotting.plot_run(fig2, ax=axes[0])
    plt.close(fig)


def test_plot_comparison(tmp_path):
    res = compare_controllers("paper-fig3", ("adaptive_backstepping", "smc", "feedback_linearization"),
                              overrides=["simulation.t_end=6"])
    fig = plotting.plot_comparison(res)
    labels = _labels(fig)
    for name in res:
        assert rf"$\theta$ {name}" in labels and rf"$e_1$ {name}" in labels
    path = tmp_path / "cmp.png"
    plotting.save(fig, path)
    assert path.stat().st_size > 20_000
    fig = plotting.plot_comparison(list(res.values()), labels=["A", "S", "F"])
    assert r"$\theta$ S" in _labels(fig)
    plt.close(fig)
    with pytest.raises(ValueError):
        plotting.plot_comparison(list(res.values()), labels=["A"])


def test_plot_without_adaptive_states_shows_s():
    r = load_scenario("paper-fig2", ["controller.type=smc", "simulation.t_end=1"]).run()
    fig = plotting.plot_run(r)
    assert r"$s = c e_1 + e_2$" in _labels(fig)
    plt.close(fig)
