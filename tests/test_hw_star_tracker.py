"""Issue 4: star-tracker error statistics over 1e5 samples match the spec
within 5 % (cross- vs about-boresight); outputs are invalid exactly inside
the keep-outs. Errors are computed here with numpy quaternion algebra."""

import numpy as np
import pytest

from heliotrope import hw

ARCSEC = np.pi / 180.0 / 3600.0


def qmul(a, b):
    """Scalar-last product matching C(a) C(b)."""
    ea, eb = a[..., :3], b[..., :3]
    e = eb * a[..., 3:] + ea * b[..., 3:] - np.cross(ea, eb)
    return np.concatenate([e, (a[..., 3] * b[..., 3] - np.sum(ea * eb, axis=-1))[..., None]], axis=-1)


def random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_noise_statistics():
    rng = np.random.default_rng(0)
    n = 100_000
    spec = {"boresight_b": [0.3, -0.5, -0.8], "cross_boresight_arcsec": 5.0, "about_boresight_arcsec": 35.0}
    q = random_quats(rng, n)
    bore = np.array(spec["boresight_b"]) / np.linalg.norm(spec["boresight_b"])
    out = hw.sample_star_tracker(spec, q, -bore, -bore, 1.0, seed=8)
    assert out["valid"].all()
    qinv = q * np.array([-1, -1, -1, 1])
    err = qmul(out["q_bi"], qinv)
    err *= np.sign(err[:, 3:4])
    phi_b = 2.0 * err[:, :3]  # small angles
    phi_s = phi_b @ out["c_bs"]  # rows: C_BS^T phi
    sd = phi_s.std(axis=0) / ARCSEC
    assert sd[0] == pytest.approx(5.0, rel=0.05)
    assert sd[1] == pytest.approx(5.0, rel=0.05)
    assert sd[2] == pytest.approx(35.0, rel=0.05)


def test_keepouts_exact():
    rng = np.random.default_rng(1)
    n = 50_000
    unit = lambda: (lambda v: v / np.linalg.norm(v, axis=1, keepdims=True))(rng.normal(size=(n, 3)))
    sun, nadir, moon = unit(), unit(), unit()
    rad = 0.2 + rng.uniform(size=n)
    out = hw.sample_star_tracker(None, random_quats(rng, n), sun, nadir, rad, seed=2, moon_b=moon)
    bore = out["c_bs"][:, 2]
    ang = lambda v: np.arccos(np.clip(v @ bore, -1.0, 1.0))
    d = np.radians
    invalid = (ang(sun) < d(40.0)) | (ang(nadir) < rad + d(20.0)) | (ang(moon) < d(12.0))
    assert np.array_equal(out["valid"], ~invalid)
    assert 0.2 < invalid.mean() < 0.9
    assert set(np.unique(out["status"])) <= {0, 1, 2, 3}
