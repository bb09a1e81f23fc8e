"""Uncertainty sampling checked against the definitions: a relative spread is relative to
|nominal| (a negative nominal keeps low < high and is not mirrored), uniform samples are uniform,
a normal keeps its given mean and spread, every choice is drawn."""
import math

import numpy as np
import pytest

from hsuv import _core
from hsuv.scenario import load_scenario
from hsuv.uncertainty import Choice, Normal, Uncertainty, Uniform

N = 4000


@pytest.fixture(scope="module")
def config():
    return load_scenario("paper-fig3").config


@pytest.fixture(scope="module")
def negative(config):
    """A parameter whose nominal value is negative, set explicitly so the test does not depend
    on a preset's sign convention."""
    name = "plant.mz_alpha"
    assert name in _core.parameter_names()
    cfg = config
    nominal = -abs(float(cfg.get_parameter(name))) or -0.4
    cfg.set_parameter(name, nominal)
    assert cfg.get_parameter(name) == nominal < 0.0
    return cfg, name, nominal


def test_uniform_bounds_of_a_negative_nominal():
    lo, hi = Uniform(rel=0.2).bounds(-3.0)
    assert lo == pytest.approx(-3.6) and hi == pytest.approx(-2.4) and lo < hi
    lo, hi = Uniform(rel=0.2).bounds(3.0)
    assert lo == pytest.approx(2.4) and hi == pytest.approx(3.6)
    assert Uniform(low=-1.0, high=2.0).bounds(-5.0) == (-1.0, 2.0)


def test_uniform_samples_of_a_negative_nominal(negative):
    cfg, name, nominal = negative
    x = Uncertainty({name: {"dist": "uniform", "rel": 0.25}}).sample(cfg, N, seed=3)[:, 0]
    lo, hi = nominal * 1.25, nominal * 0.75  # nominal < 0: 1.25 nominal is the low end
    assert np.all((x >= lo) & (x <= hi))
    # uniform on [lo, hi]: mean, quartiles and the standard deviation (hi - lo) / sqrt(12)
    width = hi - lo
    assert np.mean(x) == pytest.approx(nominal, abs=4 * width / math.sqrt(12 * N))
    assert np.std(x) == pytest.approx(width / math.sqrt(12), rel=0.05)
    for q in (0.25, 0.5, 0.75):
        assert np.mean(x <= lo + q * width) == pytest.approx(q, abs=0.03)


def test_uniform_lhs_is_stratified_and_uniform(negative):
    cfg, name, nominal = negative
    n = 200
    x = Uncertainty({name: {"dist": "uniform", "rel": 0.1}}, sampling="lhs").sample(cfg, n, seed=5)[:, 0]
    lo, hi = nominal * 1.1, nominal * 0.9
    bins = np.floor((x - lo) / (hi - lo) * n).astype(int)
    assert sorted(np.clip(bins, 0, n - 1)) == list(range(n))  # one sample per stratum


def test_normal_of_a_negative_nominal(negative):
    cfg, name, nominal = negative
    x = Uncertainty({name: {"dist": "normal", "rel_sigma": 0.1}}).sample(cfg, N, seed=11)[:, 0]
    sigma = 0.1 * abs(nominal)
    assert Normal(rel_sigma=0.1).scale(nominal) == pytest.approx(sigma) and sigma > 0
    assert np.mean(x) == pytest.approx(nominal, abs=4 * sigma / math.sqrt(N))
    assert np.std(x) == pytest.approx(sigma, rel=0.05)


def test_normal_with_a_given_mean(negative):
    cfg, name, nominal = negative
    x = Uncertainty({name: {"dist": "normal", "sigma": 0.01, "mean": 0.5}}).sample(cfg, N, seed=2)[:, 0]
    assert np.mean(x) == pytest.approx(0.5, abs=4 * 0.01 / math.sqrt(N))
    assert np.std(x) == pytest.approx(0.01, rel=0.05)


def test_choice_draws_every_value_equally(config):
    values = (4.0, 8.0, 12.0, 16.0)
    x = Uncertainty({"controller.k": {"dist": "choice", "values": list(values)}}).sample(config, N, seed=1)[:, 0]
    assert set(np.unique(x)) == set(values)
    for v in values:
        assert np.mean(x == v) == pytest.approx(1 / len(values), abs=0.03)
    u = np.array([0.0, 0.2499, 0.25, 0.74, 0.75, 0.999999])
    assert list(Choice(values=values).transform(0.0, u)) == [4.0, 4.0, 8.0, 12.0, 16.0, 16.0]
