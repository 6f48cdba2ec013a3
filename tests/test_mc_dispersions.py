"""Campaign dispersions: statistics of the draws, seeds, and errors that name the bad field."""

import datetime as dt
import sys

import numpy as np
import pytest

from conftest import ROOT

if str(ROOT) not in sys.path:          # `tests.mc_fake` is imported by its dotted path, here and in workers
    sys.path.insert(0, str(ROOT))

import heliotrope  # noqa: E402
from heliotrope import mc  # noqa: E402
from tests import mc_fake  # noqa: E402

N = 10_000


def _base():
    s = mc_fake.scenario()
    s["dispersion"] = []
    return s


def _draws(scenario, n=N, campaign_seed=3):
    disp = mc.parse_dispersions(scenario)
    return [mc.sample_run(disp, mc.run_seed(campaign_seed, i)) for i in range(n)]


def _within(value, expected, sigma_of_estimate, k=4.5):
    assert abs(value - expected) <= k * sigma_of_estimate, (value, expected, sigma_of_estimate)


def test_moments_match_the_declared_distributions():
    s = _base()
    s["dispersion"] = [
        {"path": "spacecraft.body[0].inertia_kg_m2", "kind": "scale_normal", "sigma": 0.05, "symmetric": True},
        {"path": "spacecraft.body[1].mass_kg", "kind": "scale_normal", "sigma": 0.05, "elementwise": False},
        {"path": "hw.gyro.bias_deg_h", "kind": "offset_normal", "sigma": [0.1, 0.2, 0.3]},
        {"path": "hw.gyro.arw_deg_rt_h", "kind": "normal", "mean": 0.2, "sigma": 0.02},
        {"path": "initial.omega_b_deg_s", "kind": "uniform", "low": [-0.5, -1.0, 0.0], "high": [0.5, 1.0, 2.0]},
        {"path": "mission.epoch", "kind": "offset_uniform", "low": 0.0, "high": 86400.0},
        {"path": "targets.seed", "kind": "integer", "low": 0, "high": 9},
        {"path": "hw.star_tracker.cross_boresight_arcsec", "kind": "choice", "values": [4.0, 6.0, 8.0],
         "weights": [2, 5, 3]},
        {"path": "hw.encoder[0].offset_rad", "kind": "normal", "sigma": 0.002},   # mean: the nominal, 0
    ]
    draws = _draws(s)
    i0 = np.array(s["spacecraft"]["body"][0]["inertia_kg_m2"])

    # scale_normal, element-wise and symmetric: I_ij / I0_ij - 1 ~ N(0, 0.05) for the nonzero entries
    inertia = np.array([d["spacecraft.body[0].inertia_kg_m2"] for d in draws])
    assert np.array_equal(inertia, inertia.transpose(0, 2, 1))
    ratio = inertia / i0 - 1.0
    for i, j in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]:
        _within(ratio[:, i, j].mean(), 0.0, 0.05 / np.sqrt(N))
        _within(ratio[:, i, j].std(ddof=1), 0.05, 0.05 / np.sqrt(2 * N))
    assert abs(np.corrcoef(ratio[:, 0, 0], ratio[:, 1, 1])[0, 1]) < 4.5 / np.sqrt(N)   # independent elements

    mass = np.array([d["spacecraft.body[1].mass_kg"] for d in draws])
    _within(mass.mean(), 4.0, 4.0 * 0.05 / np.sqrt(N))
    _within(mass.std(ddof=1), 0.2, 0.2 / np.sqrt(2 * N))

    bias = np.array([d["hw.gyro.bias_deg_h"] for d in draws]) - [1.0, -0.8, 0.5]
    for k, sig in enumerate([0.1, 0.2, 0.3]):
        _within(bias[:, k].mean(), 0.0, sig / np.sqrt(N))
        _within(bias[:, k].std(ddof=1), sig, sig / np.sqrt(2 * N))
        # 4th standardized moment of a normal is 3 (variance of the sample kurtosis ~ 24 / N)
        z = bias[:, k] / bias[:, k].std()
        _within(np.mean(z ** 4), 3.0, np.sqrt(24.0 / N))

    arw = np.array([d["hw.gyro.arw_deg_rt_h"] for d in draws])
    _within(arw.mean(), 0.2, 0.02 / np.sqrt(N))
    _within(arw.std(ddof=1), 0.02, 0.02 / np.sqrt(2 * N))

    omega = np.array([d["initial.omega_b_deg_s"] for d in draws])
    for k, (lo, hi) in enumerate([(-0.5, 0.5), (-1.0, 1.0), (0.0, 2.0)]):
        w = hi - lo
        assert lo <= omega[:, k].min() and omega[:, k].max() < hi
        _within(omega[:, k].mean(), (lo + hi) / 2, w / np.sqrt(12 * N))
        _within(omega[:, k].var(ddof=1), w * w / 12, w * w * np.sqrt(1 / 180 / N))   # var of U's sample var

    epoch0 = dt.datetime(2026, 6, 21, tzinfo=dt.timezone.utc)
    off = np.array([(d["mission.epoch"] - epoch0).total_seconds() for d in draws])
    assert all(isinstance(d["mission.epoch"], dt.datetime) for d in draws[:5])
    assert 0 <= off.min() and off.max() < 86400
    _within(off.mean(), 43200.0, 86400 / np.sqrt(12 * N))

    seeds = np.array([d["targets.seed"] for d in draws])
    assert all(isinstance(d["targets.seed"], int) for d in draws[:5])
    counts = np.bincount(seeds, minlength=10)
    assert len(counts) == 10
    chi2 = np.sum((counts - N / 10) ** 2 / (N / 10))
    assert chi2 < 33.7     # chi-square, 9 degrees of freedom, p = 1e-4

    st = np.array([d["hw.star_tracker.cross_boresight_arcsec"] for d in draws])
    for v, p in [(4.0, 0.2), (6.0, 0.5), (8.0, 0.3)]:
        _within(np.mean(st == v), p, np.sqrt(p * (1 - p) / N))

    enc = np.array([d["hw.encoder[0].offset_rad"] for d in draws])
    _within(enc.mean(), 0.0, 0.002 / np.sqrt(N))
    _within(enc.std(ddof=1), 0.002, 0.002 / np.sqrt(2 * N))

    # different dispersions and consecutive runs are uncorrelated
    assert abs(np.corrcoef(bias[:, 0], enc)[0, 1]) < 4.5 / np.sqrt(N)
    assert abs(np.corrcoef(enc[:-1], enc[1:])[0, 1]) < 4.5 / np.sqrt(N)


def test_elementwise_false_draws_once_for_the_array():
    s = _base()
    s["dispersion"] = [{"path": "spacecraft.body[0].inertia_kg_m2", "kind": "scale_normal", "sigma": 0.05,
                        "elementwise": False}]
    i0 = np.array(s["spacecraft"]["body"][0]["inertia_kg_m2"])
    for d in _draws(s, n=20):
        r = np.array(d["spacecraft.body[0].inertia_kg_m2"]) / i0
        assert np.allclose(r, r[0, 0], rtol=1e-15, atol=0)


def test_run_seeds_are_a_pure_function_of_campaign_seed_and_run_id():
    seeds = [mc.run_seed(0, i) for i in range(N)]
    assert len(set(seeds)) == N and all(0 <= s < 2 ** 63 for s in seeds)
    assert seeds[:3] == [mc.run_seed(0, 0), mc.run_seed(0, 1), mc.run_seed(0, 2)]
    assert mc.run_seed(1, 0) != mc.run_seed(0, 0)
    # pinned: campaign.json and `heliotrope run --mc-run` rely on this rule never changing
    assert mc.run_seed(0, 0) == 4334430513956379144


def test_a_dispersion_draws_from_its_own_stream():
    """Adding or reordering dispersions leaves the other dispersions' draws unchanged."""
    s = mc_fake.scenario()
    a = _draws(s, n=50)
    s["dispersion"] = list(reversed(s["dispersion"])) + [
        {"path": "hw.gyro.arw_deg_rt_h", "kind": "scale_normal", "sigma": 0.1}]
    b = _draws(s, n=50)
    for da, db in zip(a, b):
        assert all(da[k] == db[k] for k in da)


def test_apply_sample_sets_the_values_on_a_copy():
    s = mc_fake.scenario()
    disp = mc.parse_dispersions(s)
    sample = mc.sample_run(disp, mc.run_seed(0, 4))
    case = mc.apply_sample(s, sample)
    assert "dispersion" not in case and "dispersion" in s
    assert case["hw"]["gyro"]["bias_deg_h"] == sample["hw.gyro.bias_deg_h"]
    assert case["spacecraft"]["body"][0]["inertia_kg_m2"] == sample["spacecraft.body[0].inertia_kg_m2"]
    assert s["hw"]["gyro"]["bias_deg_h"] == [1.0, -0.8, 0.5]        # the nominal scenario is untouched


def test_nominal_disperses_a_key_absent_from_the_scenario():
    s = _base()
    s["dispersion"] = [{"path": "hw.gyro.rate_hz", "kind": "uniform", "low": 9.0, "high": 11.0, "nominal": 10.0}]
    d = mc.parse_dispersions(s)
    case = mc.apply_sample(s, mc.sample_run(d, 1))
    assert 9.0 <= case["hw"]["gyro"]["rate_hz"] < 11.0


def test_iso_string_epochs_stay_strings():
    s = _base()
    s["mission"]["epoch"] = "2026-06-21T00:00:00Z"
    s["dispersion"] = [{"path": "mission.epoch", "kind": "offset_normal", "sigma": 60.0}]
    v = mc.sample_run(mc.parse_dispersions(s), 5)["mission.epoch"]
    assert isinstance(v, str) and v.startswith("2026-06-2") and v.endswith("Z")


BAD = [
    ({"path": "hw.gyroo.bias_deg_h", "kind": "normal", "sigma": 1.0}, "dispersion[0].path", "gyroo"),
    ({"path": "spacecraft.body[5].mass_kg", "kind": "scale_normal", "sigma": 0.05}, "dispersion[0].path", "[5]"),
    ({"path": "hw.gyro.rate_hz", "kind": "scale_normal", "sigma": 0.05}, "dispersion[0].path", "nominal"),
    ({"path": "hw..gyro", "kind": "normal", "sigma": 1.0}, "dispersion[0].path", "key path"),
    ({"kind": "normal", "sigma": 1.0}, "dispersion[0].path", "missing"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "gauss", "sigma": 1.0}, "dispersion[0].kind", "gauss"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal"}, "dispersion[0].sigma", "missing"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigma": -1.0}, "dispersion[0].sigma", ">= 0"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigmaa": 1.0, "sigma": 1.0}, "dispersion[0].sigmaa",
     "unknown field"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigma": [1.0, 2.0]}, "dispersion[0].sigma", "shape"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigma": float("nan")}, "dispersion[0].sigma", "finite"),
    ({"path": "initial.omega_b_deg_s", "kind": "uniform", "low": 1.0, "high": 0.0}, "dispersion[0].high", "low"),
    ({"path": "hw.encoder[0].joint", "kind": "scale_normal", "sigma": 0.1}, "dispersion[0].path", "choice"),
    ({"path": "mission.epoch", "kind": "normal", "sigma": 60.0}, "dispersion[0].kind", "offset"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigma": 1.0, "symmetric": True}, "dispersion[0].symmetric",
     "square"),
    ({"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigma": 1.0, "elementwise": "yes"},
     "dispersion[0].elementwise", "true or false"),
    ({"path": "targets.seed", "kind": "choice", "values": []}, "dispersion[0].values", "non-empty"),
    ({"path": "targets.seed", "kind": "choice", "values": [1, 2], "weights": [1.0]}, "dispersion[0].weights",
     "one per value"),
    ({"path": "targets.seed", "kind": "integer", "low": 0.5, "high": 9}, "dispersion[0].low", "integer"),
    ({"path": "dispersion", "kind": "choice", "values": [1]}, "dispersion[0].path", "dispersions"),
]


@pytest.mark.parametrize("spec,field,words", BAD, ids=[f"{b[1]}:{b[2]}" for b in BAD])
def test_bad_dispersion_names_the_field(spec, field, words):
    s = _base()
    s["dispersion"] = [spec]
    with pytest.raises(heliotrope.ConfigError) as info:
        mc.parse_dispersions(s)
    assert isinstance(info.value, ValueError)
    problems = dict(info.value.problems)
    assert field in problems, info.value.problems
    assert words in problems[field], problems[field]
    assert field in str(info.value)


def test_every_problem_is_reported_at_once_and_before_any_run():
    s = _base()
    s["dispersion"] = [
        {"path": "hw.gyro.bias_deg_h", "kind": "normal", "sigma": 1.0},
        {"path": "hw.gyro.bias_deg_h", "kind": "offset_normal", "sigma": 1.0},       # overlaps [0]
        {"path": "spacecraft.body[0].inertia_kg_m2[1][1]", "kind": "scale_normal", "sigma": 0.1},
        {"path": "spacecraft.body[0]", "kind": "choice", "values": [1]},              # overlaps [2]
        {"path": "nope.x", "kind": "uniform", "low": 0, "high": 1},
        "not a table",
    ]
    with pytest.raises(heliotrope.ConfigError) as info:
        mc.run_campaign(s, 10, executor=mc.InlineExecutor(), runner=mc_fake.RUNNER)
    fields = [p for p, _ in info.value.problems]
    assert fields == ["dispersion[1].path", "dispersion[3].path", "dispersion[4].path", "dispersion[5]"], fields
    assert "overlaps dispersion[0].path" in dict(info.value.problems)["dispersion[1].path"]


def test_truth_is_dispersed_and_the_fsw_keeps_its_nominal_model():
    from heliotrope import mc

    scenario = {"spacecraft": {"body": [{"name": "bus", "mass_kg": 60.0}]}}
    out = mc.apply_sample(scenario, {"spacecraft.body[0].mass_kg": 63.0})
    assert out["spacecraft"]["body"][0]["mass_kg"] == 63.0
    assert out["fsw_spacecraft"]["body"][0]["mass_kg"] == 60.0
    assert scenario == {"spacecraft": {"body": [{"name": "bus", "mass_kg": 60.0}]}}
