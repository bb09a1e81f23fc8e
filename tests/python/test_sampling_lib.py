"""The parts taken from well-kept libraries, or checked against them: the quasi-random designs
(scipy.stats.qmc) and truncated normals of hsuv.uncertainty, the rank-correlation sensitivity
(hsuv.sensitivity), the TOML writer (round trips through the reader) and the JSON Schema of
scenario files (``hsuv schema``, checked with jsonschema)."""
import json
import math
import string

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.scenario import dumps_toml, list_scenarios, scenario_path
from hsuv.uncertainty import SAMPLING, Uncertainty

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")

stats = pytest.importorskip("scipy.stats")
qmc = pytest.importorskip("scipy.stats.qmc")

UNIT = {"dist": "uniform", "low": 0.0, "high": 1.0}


@pytest.fixture(scope="module")
def cfg():
    return hsuv.load_scenario("paper-fig3", overrides={"simulation.t_end": 2.0}).config


def _unit_design(sampling, d=3):
    names = ["plant.Cy_alpha", "plant.mz_alpha", "plant.Cy_delta", "plant.mz_delta"][:d]
    return Uncertainty.from_dict({"sampling": sampling, "parameters": {n: UNIT for n in names}})


# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sampling", ["lhs", "sobol", "halton"])
def test_designs_are_reproducible_and_chunk_invariant(cfg, sampling):
    u = _unit_design(sampling)
    whole = u.sample(cfg, 64, seed=5)
    assert whole.tobytes() == u.sample(cfg, 64, seed=5).tobytes()
    parts = np.vstack([u.sample(cfg, 64, 5, 0, 10), u.sample(cfg, 64, 5, 10, 64)])
    assert whole.tobytes() == parts.tobytes()
    assert not np.array_equal(whole, u.sample(cfg, 64, seed=6))
    assert whole.min() >= 0.0 and whole.max() < 1.0


@pytest.mark.parametrize("sampling", ["lhs", "sobol", "halton"])
def test_designs_fill_the_space_better_than_random(cfg, sampling):
    # centred L2 discrepancy (scipy's, an independent measure of uniformity) of 256 points in 3-d
    design = qmc.discrepancy(_unit_design(sampling).sample(cfg, 256, seed=1))
    random = qmc.discrepancy(_unit_design("random").sample(cfg, 256, seed=1))
    assert design < 0.7 * random, (design, random)


def test_lhs_has_one_run_per_stratum(cfg):
    s = _unit_design("lhs", d=4).sample(cfg, 40, seed=3)
    for j in range(4):
        assert sorted(np.floor(s[:, j] * 40).astype(int)) == list(range(40))


def test_sampling_names_and_cli_choice():
    assert SAMPLING == ("random", "lhs", "sobol", "halton")
    with pytest.raises(ValueError, match="sampling must be one of random, lhs, sobol, halton"):
        Uncertainty.from_dict({"sampling": "grid", "parameters": {}})


def _phi(x):
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


def test_relative_normal_keeps_the_sign(cfg):
    m0 = cfg.get_parameter("plant.m")
    u = Uncertainty.from_dict({"plant.m": {"dist": "normal", "rel_sigma": 0.6}})
    x = u.sample(cfg, 20000, seed=2)[:, 0]
    assert x.min() > 0.0  # an untruncated normal would draw ~5 % negative masses
    # the truncated normal on (0, inf), by hand: P(x < m0) and the mean
    a = -1.0 / 0.6
    tail = 1.0 - _phi(a)
    p_below = (_phi(0.0) - _phi(a)) / tail
    mean = m0 + 0.6 * m0 * math.exp(-a * a / 2) / math.sqrt(2 * math.pi) / tail
    assert abs(np.mean(x < m0) - p_below) < 0.01
    assert abs(x.mean() / mean - 1.0) < 0.01


def test_explicit_truncation_and_absolute_sigma(cfg):
    u = Uncertainty.from_dict({"x0.v": {"dist": "normal", "sigma": 2.0, "low": 19.0, "high": 22.0},
                               "controller.k": {"dist": "normal", "sigma": 1.0}})
    s = u.sample(cfg, 5000, seed=4)
    assert s[:, 0].min() >= 19.0 and s[:, 0].max() <= 22.0
    k0 = cfg.get_parameter("controller.k")
    assert abs(s[:, 1].mean() - k0) < 0.05 and abs(s[:, 1].std() - 1.0) < 0.03  # absolute sigma: untruncated
    assert Uncertainty.from_dict(u.to_dict()).to_dict() == u.to_dict()
    with pytest.raises(ValueError, match="high"):
        Uncertainty.from_dict({"x0.v": {"dist": "normal", "sigma": 2.0, "low": 3.0, "high": 3.0}})


def test_wide_normal_on_a_positive_parameter_is_no_failed_run():
    pytest.importorskip("pandas")
    scen = hsuv.load_scenario("paper-fig3", overrides={"simulation.t_end": 1.0})
    df = hsuv.montecarlo(scen, {"plant.lambda22": {"dist": "normal", "rel_sigma": 1.0},
                                "plant.Jz": {"dist": "normal", "rel_sigma": 1.0}}, n=24, seed=0, progress=False)
    assert (df["plant.lambda22"] > 0).all() and (df["plant.Jz"] > 0).all()
    assert (df["status"] != _core.kBatchRunFailed).all(), df.loc[df.status != 0, "message"].tolist()


# ------------------------------------------------------------------------------------------------
def _table(n=300, seed=0):
    pd = pytest.importorskip("pandas")
    rng = np.random.default_rng(seed)
    x1, x2, x3 = rng.random(n), rng.random(n), rng.random(n)
    y = np.exp(3.0 * x1) - 2.0 * x2 + 0.05 * rng.standard_normal(n)  # x1 up, x2 down, x3 nothing
    df = pd.DataFrame({"plant.Cy_alpha": x1, "plant.mz_alpha": x2, "plant.Jz": x3, "rms_e1": y,
                       "controller.k": np.full(n, 8.0)})
    df.attrs["nominal"] = {"plant.Cy_alpha": 0.5, "plant.mz_alpha": 0.5, "plant.Jz": 0.5, "controller.k": 8.0}
    return df


def _ranks(v):
    r = np.empty(len(v))
    r[np.argsort(v)] = np.arange(1, len(v) + 1)
    return r


def test_rank_correlations_against_hand_formulas():
    from hsuv.sensitivity import rank_correlations

    df = _table()
    rc = rank_correlations(df, "rms_e1")
    assert list(rc.index[:2]) == ["plant.Cy_alpha", "plant.mz_alpha"]
    assert rc.loc["plant.Cy_alpha", "prcc"] > 0.9 and rc.loc["plant.mz_alpha", "prcc"] < -0.5
    assert rc.loc["plant.Jz", "prcc_p"] > 1e-3 and rc.loc["plant.Cy_alpha", "prcc_p"] < 1e-10
    assert math.isnan(rc.loc["controller.k", "prcc"])  # no spread, no index
    # Spearman = Pearson of the ranks; PRCC = -P_jy / sqrt(P_jj P_yy), P the inverse of the rank
    # correlation matrix (the partial correlation formula, not the residual fit of the code)
    names = ["plant.Cy_alpha", "plant.mz_alpha", "plant.Jz"]
    R = np.column_stack([_ranks(df[c].to_numpy()) for c in names + ["rms_e1"]])
    P = np.linalg.inv(np.corrcoef(R, rowvar=False))
    for j, name in enumerate(names):
        rho = np.corrcoef(R[:, j], R[:, -1])[0, 1]
        assert rc.loc[name, "spearman"] == pytest.approx(rho, abs=1e-12)
        assert rc.loc[name, "prcc"] == pytest.approx(-P[j, -1] / math.sqrt(P[j, j] * P[-1, -1]), abs=1e-10)
    with pytest.raises(ValueError, match="no column 'nope'"):
        rank_correlations(df, "nope")


SOBOL_SPREAD = {"parameters": {"plant.lambda66": {"dist": "uniform", "rel": 0.2},
                               "plant.Cy_alpha": {"dist": "uniform", "rel": 0.2},
                               # no effect: the moment it modulates has amplitude 0 in paper-fig3
                               "perturbation.moment_frequency": {"dist": "uniform", "low": 0.5, "high": 2.0}}}


def test_sobol_indices_of_the_simulator():
    pytest.importorskip("pandas")
    if not hasattr(stats, "sobol_indices"):
        pytest.skip("scipy < 1.11")
    from hsuv.sensitivity import rank_correlations, sobol_indices

    over = {"simulation.t_end": 7.0}
    si = sobol_indices("paper-fig3", "max_e1_after", SOBOL_SPREAD, n=64, seed=3, overrides=over)
    assert si.attrs["runs"] == 64 * (3 + 2)
    assert si.index[0] == "plant.lambda66"
    # a parameter the runs do not depend on: every f_AB equals f_A, so the total index is exactly 0
    assert si.loc["perturbation.moment_frequency", "total_order"] == 0.0
    assert si.loc["plant.lambda66", "total_order"] > 0.5
    lo, hi = si["first_order_low"], si["first_order_high"]
    assert (lo[:2] <= hi[:2]).all()
    assert np.isnan(lo["perturbation.moment_frequency"])  # degenerate: no interval
    again = sobol_indices("paper-fig3", "max_e1_after", SOBOL_SPREAD, n=64, seed=3, overrides=over,
                          confidence_level=None)
    assert np.array_equal(again["total_order"].to_numpy(), si["total_order"].to_numpy())
    # the same ranking as the rank correlations of an ordinary sweep
    df = hsuv.montecarlo("paper-fig3", SOBOL_SPREAD, n=64, seed=3, overrides=over, progress=False)
    assert rank_correlations(df, "max_e1_after").index[0] == "plant.lambda66"
    with pytest.raises(ValueError, match="power of 2"):
        sobol_indices("paper-fig3", "max_e1_after", SOBOL_SPREAD, n=60, overrides=over)
    with pytest.raises(ValueError, match="unknown metric"):
        sobol_indices("paper-fig3", "max_e1_aftr", SOBOL_SPREAD, n=64, overrides=over)
    with pytest.raises(ValueError, match="runs give no finite"):
        sobol_indices("paper-fig3", "rms_e1", {"plant.m": {"dist": "choice", "values": [-1.0, 1600.0]}}, n=8,
                      overrides=over)


# ------------------------------------------------------------------------------------------------
def _random_string(rng, n):
    pool = [chr(c) for c in range(0, 0x80)] + list("äöü€𝛼θ✓ \\\"'")
    return "".join(rng.choice(pool) for _ in range(n))


def _random_float(rng):
    kind = rng.integers(0, 6)
    if kind == 0:
        return float(rng.choice([math.inf, -math.inf, 0.0, -0.0, 5e-324, 1.7976931348623157e308]))
    if kind == 1:
        return float(rng.standard_normal() * 10.0 ** rng.integers(-300, 300))
    bits = rng.integers(0, 2**63, dtype=np.uint64) | (np.uint64(rng.integers(0, 2)) << np.uint64(63))
    v = float(np.array([bits], dtype=np.uint64).view(np.float64)[0])
    return v if math.isfinite(v) else 1.5


def _random_value(rng, depth=0):
    kind = rng.integers(0, 6 if depth < 2 else 4)
    if kind == 0:
        return _random_float(rng)
    if kind == 1:
        return int(rng.integers(-2**62, 2**62))
    if kind == 2:
        return _random_string(rng, int(rng.integers(0, 12)))
    if kind == 3:
        return bool(rng.integers(0, 2))
    if kind == 4:
        return [_random_float(rng) for _ in range(int(rng.integers(0, 4)))]
    return {_random_string(rng, int(rng.integers(1, 6))): _random_value(rng, depth + 1)
            for _ in range(int(rng.integers(1, 4)))}


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()  # bit for bit, -0.0 included
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(map(_same, a, b))
    return type(a) is type(b) and a == b


def test_toml_writer_round_trips_random_documents():
    rng = np.random.default_rng(12)
    for _ in range(300):
        doc = {"name": _random_string(rng, 8)}
        for _ in range(int(rng.integers(1, 4))):
            doc[_random_string(rng, int(rng.integers(1, 8)))] = {
                _random_string(rng, int(rng.integers(1, 8))): _random_value(rng, 1) for _ in range(4)}
        text = dumps_toml(doc)
        assert _same(tomllib.loads(text), doc), text
    nan = tomllib.loads(dumps_toml({"s": {"x": math.nan}}))["s"]["x"]
    assert math.isnan(nan)


def test_toml_writer_escapes_control_characters():
    doc = {"description": "del\x7f bell\x07 tab\t nl\n quote\" back\\", "a": {"k\x7f": "\x00\x1f"}}
    assert tomllib.loads(dumps_toml(doc)) == doc


@pytest.mark.parametrize("name", list_scenarios())
def test_dump_config_round_trips_bit_for_bit(name):
    scen = hsuv.load_scenario(name)
    again = hsuv.Scenario(tomllib.loads(scen.to_toml()))
    assert _same(again.to_dict(), scen.to_dict())


# ------------------------------------------------------------------------------------------------
jsonschema = pytest.importorskip("jsonschema")


@pytest.fixture(scope="module")
def schema(tmp_path_factory):
    from hsuv.cli import main

    out = tmp_path_factory.mktemp("schema") / "scenario.schema.json"
    assert main(["schema", "--out", str(out)]) == 0
    s = json.loads(out.read_text())
    jsonschema.Draft202012Validator.check_schema(s)
    return s


@pytest.mark.parametrize("name", list_scenarios())
def test_schema_accepts_the_shipped_and_dumped_scenarios(schema, name):
    with open(scenario_path(name), "rb") as f:
        jsonschema.validate(tomllib.load(f), schema)
    jsonschema.validate(tomllib.loads(hsuv.load_scenario(name).to_toml()), schema)


@pytest.mark.parametrize("doc, where", [
    ({"controler": {"type": "smc"}}, "controler"),
    ({"controller": {"tpye": "smc"}}, "tpye"),
    ({"controller": {"type": "smcc"}}, "smcc"),
    ({"simulation": {"t_end": "ten"}}, "ten"),
    ({"uncertainty": {"sampling": "grid"}}, "grid"),
    ({"uncertainty": {"parameters": {"plant.Cy_alfa": {"dist": "uniform", "rel": 0.2}}}}, "Cy_alfa"),
    ({"uncertainty": {"parameters": {"plant.Cy_alpha": {"dist": "uniform", "rel": -0.2}}}}, "rel"),
])
def test_schema_rejects_what_the_loader_rejects(schema, doc, where):
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema)
    with pytest.raises(ValueError):
        s = hsuv.Scenario(doc)
        if "uncertainty" in doc:
            from hsuv.uncertainty import parse_uncertainty

            parse_uncertainty(s.uncertainty)


def test_schema_choices_come_from_the_loader(schema):
    props = schema["properties"]
    assert set(props) == set(hsuv.scenario.SCHEMA) | {"name", "description"}
    assert set(props["controller"]["properties"]["type"]["enum"]) == set(hsuv.scenario.CONTROLLER_TYPES)
    assert props["uncertainty"]["properties"]["sampling"]["enum"] == list(SAMPLING)
    assert set(props["uncertainty"]["properties"]["parameters"]["propertyNames"]["enum"]) == set(_core.parameter_names())
    for section, keys in hsuv.scenario.SCHEMA.items():
        if keys is not None:
            assert set(props[section]["properties"]) == set(keys)
