"""Issue 4: gyro Allan deviation of 24 h at rest (pooled over axes) recovers
ARW and bias instability within 10 %; the flicker floor is flat from 10 s
to beyond 1000 s. The Allan deviation is computed here with numpy,
independently of the Rust implementation. Tolerances: validation/hw/README.md.
"""

import numpy as np
import pytest

import heliotrope
from heliotrope import hw

DAY = 86_400.0
DEG_H = np.pi / 180.0 / 3600.0


@pytest.fixture(scope="module")
def default_day():
    spec = {"rate_hz": 10.0, "arw_deg_rt_h": 0.15, "bias_instability_deg_h": 0.5, "rrw_deg_h_rt_h": 0.3,
            "bias_deg_h": [1.0, -0.8, 0.5], "scale_factor_ppm": 200.0, "quantization_rad_s": 0.0}
    return spec, hw.simulate_gyro(spec, [0.0, 0.0, 0.0], DAY, seed=11)


def test_shape_and_contract(default_day):
    spec, x = default_day
    assert x.shape == (864_000, 3) and x.dtype == np.float64
    # Without flicker and RRW the mean at rest is the constant bias, to the
    # ARW's 1-sigma of N / sqrt(T) = 0.03 deg/h over 24 h (5 sigma here).
    quiet = dict(spec, bias_instability_deg_h=0.0, rrw_deg_h_rt_h=0.0)
    y = hw.simulate_gyro(quiet, [0.0, 0.0, 0.0], DAY, seed=12)
    assert np.allclose(y.mean(axis=0) / DEG_H, spec["bias_deg_h"], atol=5 * 0.15 / np.sqrt(24.0))


def test_allan_recovers_arw_and_bias_instability(default_day):
    spec, x = default_day
    tau, adev = hw.allan_deviation(x - x.mean(axis=0), 0.1)
    fit = hw.fit_allan(tau, adev)
    assert fit["arw_deg_rt_h"] == pytest.approx(spec["arw_deg_rt_h"], rel=0.10)
    assert fit["bias_instability_deg_h"] == pytest.approx(spec["bias_instability_deg_h"], rel=0.10)
    # Classical read-out: sigma(1 s) in deg/s x 60 is the ARW in deg/sqrt(h).
    i = int(np.argmin(abs(tau - 1.0)))
    assert adev[i] / (np.pi / 180.0 / 60.0) == pytest.approx(spec["arw_deg_rt_h"], rel=0.10)


def test_flicker_floor_flat_10_to_3000_s():
    spec = {"rate_hz": 10.0, "arw_deg_rt_h": 0.0, "rrw_deg_h_rt_h": 0.0, "bias_instability_deg_h": 0.5, "quantization_rad_s": 0.0}
    x = hw.simulate_gyro(spec, [0.0, 0.0, 0.0], DAY, seed=5)
    tau, adev = hw.allan_deviation(x, 0.1)
    band = (tau >= 10.0) & (tau <= 3000.0)
    ratio = adev[band] / (hw.FLICKER_FLOOR * 0.5 * DEG_H)
    assert band.sum() >= 25
    assert np.all(abs(ratio - 1.0) < 0.10), ratio


def test_determinism_and_streams():
    spec = {"rate_hz": 10.0}
    a = hw.simulate_gyro(spec, [0.01, 0.0, 0.0], 60.0, seed=3)
    b = hw.simulate_gyro(spec, [0.01, 0.0, 0.0], 60.0, seed=3)
    c = hw.simulate_gyro(spec, [0.01, 0.0, 0.0], 60.0, seed=4)
    d = hw.simulate_gyro(spec, [0.01, 0.0, 0.0], 60.0, seed=3, name="gyro2")
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c) and not np.array_equal(a, d)


def test_scale_factor_saturation_quantisation():
    spec = {"arw_deg_rt_h": 0.0, "bias_instability_deg_h": 0.0, "rrw_deg_h_rt_h": 0.0, "bias_deg_h": 0.0,
            "scale_factor_ppm": [1000.0, 0.0, -1000.0], "quantization_rad_s": 1e-4, "range_deg_s": 10.0}
    x = hw.simulate_gyro(spec, [0.1, 0.15, 0.5], 1.0, seed=1)
    # (1 + s) omega, the third axis clipped at 10 deg/s; all quantised to 1e-4 rad/s.
    assert np.allclose(x, [0.1001, 0.15, np.round(np.radians(10.0), 4)], atol=1e-12)


def test_bad_spec_names_every_field():
    with pytest.raises(heliotrope.ConfigError) as e:
        hw.simulate_gyro({"rate_hz": -1.0, "arw_deg_rt_h": "x", "colour": 1}, [0, 0, 0], 1.0, seed=0)
    paths = {p for p, _ in e.value.problems}
    assert {"gyro.rate_hz", "gyro.arw_deg_rt_h", "gyro.colour"} <= paths


@pytest.mark.parametrize("call, words", [
    (lambda: hw.allan_deviation(np.zeros(1000), 0.0), "dt_s: must be a finite sample period"),
    (lambda: hw.allan_deviation(np.zeros(2), 0.1), "rate: expected at least 3 samples"),
    (lambda: hw.allan_deviation([0.0, np.nan, 0.0, 0.0], 0.1), "rate: every sample must be finite"),
    (lambda: hw.allan_deviation(np.zeros(100), 0.1, m=[51]), "m: averaging factors must lie in [1, 50]"),
    (lambda: hw.fit_allan([], []), "tau_s, adev: expected two 1-D arrays"),
    (lambda: hw.fit_allan([1.0, 2.0, 3.0], [0.0, 1.0, 1.0]), "adev: every value must be finite and > 0"),
])
def test_allan_tools_refuse_what_has_no_deviation(call, words):
    # Before, these returned NaN (with a RuntimeWarning) or zeros as if fitted.
    with pytest.raises(ValueError) as e:
        call()
    assert words in str(e.value)
