"""The figures read at a glance, checked on the drawn figure: titles wrapped (never cut with
"..."), tick labels apart (their window extents do not overlap), legends off the data (no line
vertex under a legend box), every panel's y range covering its lines, the elevator axis scaled to
the signal, the limit labelled in the axis units, and distinct colours / line styles."""
import itertools
import math

import numpy as np
import pytest

mpl = pytest.importorskip("matplotlib")
mpl.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402

import hsuv  # noqa: E402
from hsuv import plotting, sweep_plots  # noqa: E402
from hsuv.scenario import compare_controllers, load_scenario  # noqa: E402

LONG = ("A deliberately long description of a scenario that goes on to name the vehicle, the "
        "controller with all of its gains, the perturbation and the uncertainty table, and then "
        "keeps going well past one line of a figure title, ending in the word zebra")


@pytest.fixture(scope="module")
def fig2():
    return load_scenario("paper-fig2").run()


@pytest.fixture(scope="module")
def fig3_compare():
    return compare_controllers("paper-fig3", ("adaptive_backstepping", "smc", "feedback_linearization"),
                               overrides=["simulation.t_end=6"])


def _drawn(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _overlaps(a, b, tol=0.5):
    return a.x0 < b.x1 - tol and b.x0 < a.x1 - tol and a.y0 < b.y1 - tol and b.y0 < a.y1 - tol


def _data_lines(ax):
    """The lines drawn in data coordinates (not axhline / axvline, which span the axes)."""
    return [ln for ln in ax.get_lines() if ln.get_visible() and ln.get_transform() == ax.transData
            and len(ln.get_xdata()) > 0]


def assert_legends_off_the_data(fig):
    _drawn(fig)
    checked = 0
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        box = leg.get_window_extent()
        for ln in _data_lines(ax):
            xy = np.column_stack([np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)])
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            pts = ax.transData.transform(xy)
            inside = ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1))
            assert not inside.any(), f"legend of {ax.get_title()!r} covers {inside.sum()} points of {ln.get_label()!r}"
        checked += 1
    assert checked > 0


def assert_ylim_covers_the_lines(fig):
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        for ln in _data_lines(ax):
            y = np.asarray(ln.get_ydata(), float)
            y = y[np.isfinite(y)]
            assert y.min() >= lo and y.max() <= hi, (ax.get_title(), ln.get_label(), y.min(), y.max(), lo, hi)


def assert_tick_labels_apart(fig):
    renderer = _drawn(fig)
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for axis in (ax.xaxis, ax.yaxis):
            boxes = [t.get_window_extent(renderer) for t in axis.get_ticklabels()
                     if t.get_visible() and t.get_text()]
            for a, b in itertools.combinations(boxes, 2):
                assert not _overlaps(a, b), f"tick labels overlap in {ax.get_xlabel()!r}"


def _title(fig):
    return fig._suptitle.get_text()


# ------------------------------------------------------------------------------------------------
def test_long_titles_are_wrapped_not_cut():
    scen = hsuv.Scenario({**load_scenario("paper-fig2", ["simulation.t_end=1"]).data, "description": LONG})
    fig = plotting.plot_run(scen.run())
    title = _title(fig)
    assert "..." not in title
    assert " ".join(title.split()).find(LONG) >= 0  # every word, in order
    renderer = _drawn(fig)
    assert fig._suptitle.get_window_extent(renderer).width <= fig.bbox.width
    plt.close(fig)


def test_elevator_axis_follows_a_small_signal(fig2):
    fig = plotting.plot_run(fig2)
    a_de = fig.axes[2]
    de = np.degrees(fig2.delta_e)
    lo, hi = a_de.get_ylim()
    assert lo <= de.min() and hi >= de.max()
    # ~1 deg of elevator against a 30 deg limit: the view is a few times the signal, not +-30
    assert hi - lo < 4.0 * (de.max() - de.min())
    assert "30 deg" in a_de.get_title() and "off scale" in a_de.get_title()
    assert_ylim_covers_the_lines(fig)
    plt.close(fig)


def test_elevator_limits_drawn_when_in_range_and_labelled_in_radians():
    r = load_scenario("paper-fig3", ["vehicle.delta_max_deg=3", "simulation.t_end=2"]).run()
    fig = plotting.plot_run(r, degrees=False)
    a_de = fig.axes[2]
    lims = [ln for ln in a_de.get_lines() if ln.get_label().startswith("limit")]
    assert lims, "the limit lines are drawn when the elevator reaches them"
    text = " ".join(t.get_text() for t in a_de.get_legend().get_texts())
    assert f"{math.radians(3):.3g} rad" in text and "1 rad" not in text
    lo, hi = a_de.get_ylim()
    assert lo < -math.radians(3) and hi > math.radians(3)
    assert_ylim_covers_the_lines(fig)
    plt.close(fig)
    # off scale, in radians: 0.524 rad, not "1 rad"
    fig = plotting.plot_run(load_scenario("paper-fig2", ["simulation.t_end=1"]).run(), degrees=False)
    assert "0.524 rad" in fig.axes[2].get_title()
    plt.close(fig)


def test_run_legends_do_not_cover_data(fig2, fig3_compare):
    for fig in (plotting.plot_run(fig2), plotting.plot_comparison(fig3_compare)):
        assert_legends_off_the_data(fig)
        assert_ylim_covers_the_lines(fig)
        plt.close(fig)


def test_legends_are_short(fig3_compare):
    fig = plotting.plot_comparison(fig3_compare)
    for ax in fig.axes:
        if ax.get_legend() is not None:
            assert len(ax.get_legend().get_texts()) <= 6, ax.get_title()
    assert len(fig.legends) == 1 and len(fig.legends[0].get_texts()) == 3  # the runs, once
    plt.close(fig)


def _distinct(colors, min_distance=0.25):
    rgb = [np.array(to_rgb(c)) for c in colors]
    return all(np.linalg.norm(a - b) >= min_distance for a, b in itertools.combinations(rgb, 2))


def test_colours_and_styles(fig2, fig3_compare):
    fig = plotting.plot_run(fig2)
    a_theta, a_phi = fig.axes[0], fig.axes[8]
    theta = next(ln for ln in a_theta.get_lines() if ln.get_label() == r"$\theta$")
    ref = next(ln for ln in a_theta.get_lines() if ln.get_label().startswith("reference"))
    assert theta.get_linestyle() == "-" and ref.get_linestyle() == "--"
    estimates = [ln for ln in a_phi.get_lines() if "phi" in ln.get_label()]
    assert len(estimates) == 5 and _distinct([ln.get_color() for ln in estimates])
    assert all(ln.get_alpha() in (None, 1.0) for ln in estimates)
    plt.close(fig)
    fig = plotting.plot_comparison(fig3_compare)
    runs = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith(r"$\theta$ ")]
    assert len(runs) == 3 and _distinct([ln.get_color() for ln in runs])
    assert runs[0].get_linestyle() == "-"
    assert len({ln.get_linestyle() for ln in runs}) == 3  # runs on top of each other stay visible
    plt.close(fig)


def test_open_loop_run_plot():
    r = load_scenario("paper-fig2", ["controller.type=open_loop", "controller.elevator_deg=0.5",
                                     "simulation.t_end=2"]).run()
    fig = plotting.plot_run(r)
    assert "open loop" in fig.axes[8].get_title()
    lo, hi = fig.axes[8].get_xlim()
    assert lo <= 0.0 and hi >= 2.0
    assert_legends_off_the_data(fig)
    assert_ylim_covers_the_lines(fig)
    plt.close(fig)


# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sweep_table():
    """A metrics table like hsuv.montecarlo's, with the spreads that crowd tick labels: a speed
    known to 5 digits, a control effort of 1e-5, an angle of a few degrees."""
    pd = pytest.importorskip("pandas")
    rng = np.random.default_rng(4)
    n = 200
    df = pd.DataFrame({
        "run": np.arange(n), "status": np.zeros(n, int), "verdict": ["tracked"] * (n - 3) + ["lost_tracking"] * 3,
        "rms_e1": rng.uniform(0.0093, 0.0159, n), "max_e1": rng.uniform(0.0371, 0.0605, n),
        "max_e1_after": rng.uniform(0.0079, 0.0135, n), "exit_speed": 32.83561 + 0.01551 * rng.random(n),
        "control_effort": rng.uniform(1.2345e-5, 9.876e-5, n), "max_delta": rng.uniform(0.1071, 0.1932, n),
        "plant.Cy_alpha": rng.uniform(2.4, 3.6, n), "plant.mz_alpha": rng.uniform(0.32, 0.48, n),
    })
    df["rms_e1"] += 0.004 * (df["plant.mz_alpha"] - 0.4) / 0.08  # a real effect to find
    df.attrs["nominal"] = {"plant.Cy_alpha": 3.0, "plant.mz_alpha": 0.4}
    return df


@pytest.mark.parametrize("plot", ["plot_histograms", "plot_cdfs"])
def test_sweep_tick_labels_do_not_overlap(sweep_table, plot):
    fig = getattr(sweep_plots, plot)(sweep_table)
    assert_tick_labels_apart(fig)
    assert "..." not in _title(fig)
    plt.close(fig)


def test_sweep_sensitivity_names_every_parameter(sweep_table):
    fig = sweep_plots.plot_sensitivity(sweep_table, "rms_e1")
    ax = fig.axes[0]
    names = [t.get_text() for t in ax.get_yticklabels()]
    assert names[0] == "plant.mz_alpha" and set(names) == {"plant.Cy_alpha", "plant.mz_alpha"}
    assert_tick_labels_apart(fig)
    plt.close(fig)
    fig = sweep_plots.plot_sensitivity_map(sweep_table)
    assert len(fig.axes[0].collections[0].get_offsets()) == len(sweep_table)  # every run shown
    plt.close(fig)


def test_success_rate_lines_distinct(sweep_table):
    fig = sweep_plots.plot_success_rate(sweep_table)
    lines = fig.axes[0].get_lines()
    assert len(lines) == 3 and _distinct([ln.get_color() for ln in lines])
    assert len({ln.get_linestyle() for ln in lines}) == 3
    plt.close(fig)
