"""Figures and the HTML report (heliotrope.report) from synthetic telemetry.

The fixture builds a realistic two-hour, 1 Hz telemetry set of both cases that
follows the runner's contract: passes over targets with ~1 deg/s peak rates,
1.5 deg/s slews with their pointing-error spikes, the 4-deg stepping saw-tooth
of the Sun-tracking drive, eclipses and the battery's DoD ramps.
"""

from __future__ import annotations

import base64
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from heliotrope import report

PERIOD_S = 5700.0            # ~525 km orbit
INCL_DEG = 97.5              # Sun-synchronous
ECLIPSE = (0.60, 0.97)       # orbit-phase fraction in the Earth's shadow (~35 min)
STEP_DEG = 4.0
P_MAX_W = 110.0
BUS_W = 50.0
BATTERY_WH = 200.0
ETA = 0.95

_KELLY = (np.array([0.0, 30.0, 50.0, 60.0, 80.0, 85.0, 180.0]),
          np.array([1.0, 0.866, 0.635, 0.450, 0.100, 0.0, 0.0]))


def _kelly(beta_deg):
    return np.interp(np.abs(beta_deg), *_KELLY)


def _wrap(x):
    return (x + 180.0) % 360.0 - 180.0


def _ground_track(t):
    u = 2 * np.pi * t / PERIOD_S + 0.3
    i = np.radians(INCL_DEG)
    lat = np.degrees(np.arcsin(np.sin(i) * np.sin(u)))
    lon = np.degrees(np.arctan2(np.cos(i) * np.sin(u), np.cos(u))) + 20.0 - 360.0 * t / 86164.0
    return lat, _wrap(lon)


def _schedule(t_end, rng):
    """Passes 6-8 min long, starting 15-20 min apart (the paper's spacing)."""
    passes, start = [], 200.0
    while True:
        dur = rng.uniform(360.0, 480.0)
        if start + dur + 160.0 > t_end:
            break
        passes.append((start, start + dur))
        start += rng.uniform(900.0, 1200.0)
    return passes


def _case(name, t, passes, pass_ids, peaks, rng):
    n = t.size
    art = name == "sun_track"
    phase = (t / PERIOD_S) % 1.0
    dist = np.minimum(np.abs(phase - ECLIPSE[0]), np.abs(phase - ECLIPSE[1])) * PERIOD_S
    inside = (phase >= ECLIPSE[0]) & (phase < ECLIPSE[1])
    illum = np.where(inside, 0.0, 1.0)
    ramp = dist < 8.0                       # penumbra, ~8 s each side
    illum[ramp] = np.where(inside[ramp], 0.5 - dist[ramp] / 16.0, 0.5 + dist[ramp] / 16.0)
    lit = illum > 0.0

    rate = np.full(n, 0.065)
    pe = np.full(n, np.nan)
    ops = np.zeros(n, bool)
    slew = np.zeros(n, bool)
    tid = np.full(n, -1, int)
    bump = np.zeros(n)                      # desired-angle excursion during slews
    oop = np.full(n, 0.3)                   # out-of-plane Sun angle (big in slews)
    hw = np.full(n, 0.05)
    sigma = 0.249 if art else 0.221         # Rayleigh: 2-sigma ~ 0.62 / 0.55 deg
    prev_end = 100.0
    for k, ((a, b), target, peak) in enumerate(zip(passes, pass_ids, peaks)):
        tid[(t >= prev_end) & (t < b)] = target
        p = (t >= a) & (t < b)
        ops |= p
        mid = 0.5 * (a + b)
        rate[p] = 0.065 + (peak - 0.065) / (1.0 + ((t[p] - mid) / 70.0) ** 2)
        pe[p] = sigma * np.sqrt(-2.0 * np.log(rng.uniform(1e-9, 1.0, p.sum())))
        # Slew to the next target right after the pass: 100 s trapezoid at 1.5 deg/s.
        s = (t >= b) & (t < b + 100.0)
        slew |= s
        ts = t[s] - b
        rate[s] = 1.5 * np.clip(np.minimum(ts, 100.0 - ts) / 20.0, 0.0, 1.0)
        pe[s] = 120.0 * (1.0 - ts / 100.0) + 3.0
        bump[s] = 25.0 * np.sin(np.pi * ts / 100.0)
        oop[s] = 0.3 + 35.0 * np.sin(np.pi * ts / 100.0) ** 2
        hw[s] = 0.05 + 0.25 * np.sin(np.pi * ts / 100.0)
        settle = (t >= b + 100.0) & (t < (passes[k + 1][0] if k + 1 < len(passes) else t[-1] + 1))
        tz = t[settle] - b - 100.0
        pe[settle] = 3.0 * np.exp(-tz / 15.0) + np.abs(rng.normal(0, 0.05, settle.sum()))
        rate[settle] += 0.2 * np.exp(-tz / 12.0) * np.abs(np.cos(tz / 3.0))
        if k + 1 < len(passes):
            tid[settle] = pass_ids[k + 1]
        prev_end = b
    pe[tid < 0] = np.nan
    rate = np.abs(rate + rng.normal(0.0, 0.004 if art else 0.002, n))

    arrays = {}
    for j in range(2):
        des = _wrap(360.0 * t / PERIOD_S - 150.0 + bump + 0.2 * j)
        if art:
            theta = np.empty(n)
            th = des[0]
            for m in range(n):             # stepper: move 4 deg once the error reaches 4 deg
                e = _wrap(des[m] - th)
                if abs(e) >= STEP_DEG:
                    th = _wrap(th + STEP_DEG * np.sign(e) * np.floor(abs(e) / STEP_DEG))
                theta[m] = th
        else:
            theta = np.full(n, 0.0)
        est = theta + rng.normal(0.0, 0.05, n)
        err = _wrap(des - est)
        if art:
            sun = np.hypot(err, oop)
        else:
            sun = 20.0 + 15.0 * (1.0 - np.cos(2 * np.pi * t / PERIOD_S)) + oop
        sun = np.where(lit, sun, np.nan)
        arrays[j] = (theta, des, err, sun)
    gamma = np.where(lit, 0.5 * (_kelly(arrays[0][3]) + _kelly(arrays[1][3])), 0.0)
    power = gamma * illum * P_MAX_W
    dod = np.empty(n)
    d = 0.18
    for m in range(n):
        net = power[m] * ETA - BUS_W if power[m] * ETA > BUS_W else (power[m] - BUS_W) / ETA
        d = min(1.0, max(0.0, d - net / (BATTERY_WH * 3600.0)))
        dod[m] = d
    lat, lon = _ground_track(t)
    data = {"t_s": t, "body_rate_deg_s": rate, "pointing_error_deg": pe, "payload_op": ops,
            "slewing": slew, "target_id": tid}
    for j in range(2):
        theta, des, err, sun = arrays[j]
        data |= {f"theta_deg_{j}": theta, f"theta_des_deg_{j}": des, f"artic_error_deg_{j}": err,
                 f"array_sun_angle_deg_{j}": sun}
    data |= {"power_coeff": gamma, "illumination": illum, "power_w": power, "dod": dod, "lat_deg": lat,
             "lon_deg": lon, "wheel_momentum_nms": hw}
    return pd.DataFrame(data)


def _summary(df, wall_s):
    pe = df["pointing_error_deg"].to_numpy()
    ops = df["payload_op"].to_numpy() & np.isfinite(pe)
    lit = df["illumination"].to_numpy() > 0.5
    slews = int(np.sum(np.diff(df["slewing"].to_numpy().astype(int)) == 1))
    th = np.unwrap(df["theta_deg_0"].to_numpy(), period=360.0)
    return {
        "pointing_error_2sigma_deg": float(np.percentile(pe[ops], 95.45)),
        "pointing_error_max_deg": float(pe[ops].max()),
        "array_sun_angle_mean_deg": float(np.nanmean(df["array_sun_angle_deg_0"].to_numpy()[lit])),
        "power_coefficient_mean_sunlit": float(df["power_coeff"].to_numpy()[lit].mean()),
        "energy_generated_wh": float(df["power_w"].sum() / 3600.0),
        "dod_max": float(df["dod"].max()), "dod_min": float(df["dod"].min()),
        "payload_duty_cycle": float(ops.mean()), "slew_count": slews,
        "max_body_rate_deg_s": float(df["body_rate_deg_s"].max()),
        "max_slew_rate_deg_s": float(df["body_rate_deg_s"][df["slewing"]].max()),
        "attitude_knowledge_error_2sigma_deg": 0.0123, "estimator_3sigma_containment": 0.991,
        "array_steps": int(np.sum(np.abs(np.diff(th)) > 1.0)),
        "wheel_momentum_max_nms": float(df["wheel_momentum_nms"].max()),
        "sim_duration_s": float(df["t_s"].iloc[-1]), "wall_time_s": wall_s,
    }


@pytest.fixture(scope="session")
def mission():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 7200.0, 1.0)
    passes = _schedule(t[-1], rng)
    n_targets = 120
    pass_ids = rng.choice(n_targets, size=len(passes), replace=False)
    peaks = rng.uniform(0.6, 1.05, len(passes))
    lat = rng.uniform(-70.0, 70.0, n_targets)
    lon = rng.uniform(-180.0, 180.0, n_targets)
    for (a, b), k in zip(passes, pass_ids):       # tracked targets lie near the ground track
        la, lo = _ground_track(np.array([0.5 * (a + b)]))
        lat[k], lon[k] = la[0] + rng.uniform(-3, 3), _wrap(lo[0] + rng.uniform(-4, 4))
    targets = pd.DataFrame({"target_id": np.arange(n_targets), "lat_deg": lat, "lon_deg": lon,
                            "alt_km": rng.uniform(0.0, 2.0, n_targets)})
    tracked = pd.DataFrame({"target_id": pass_ids, "start_s": [a for a, _ in passes],
                            "end_s": [b for _, b in passes]})
    cases = {name: _case(name, t, passes, pass_ids, peaks, np.random.default_rng(i + 1))
             for i, name in enumerate(("fixed", "sun_track"))}
    summaries = {"fixed": _summary(cases["fixed"], 0.8), "sun_track": _summary(cases["sun_track"], 1.1)}
    scenario = {"name": "synthetic two-hour test mission",
                "orbit": {"kind": "sso", "alt_km": 525.0, "ltan_h": 15.0, "epoch": "2024-03-20T00:00:00 UTC"},
                "power": {"battery_wh": BATTERY_WH, "bus_load_w": BUS_W, "dod_initial": 0.18, "dod_limit": 0.2},
                "rates": {"dynamics_step_ns": 100_000_000, "fsw_period_ns": 100_000_000},
                "targets": {"count": n_targets, "seed": 7}, "note": "<script>alert('x')</script>"}
    return cases, targets, tracked, summaries, scenario


@pytest.fixture(scope="session")
def rendered(mission, tmp_path_factory):
    cases, targets, passes, summaries, scenario = mission
    out = tmp_path_factory.mktemp("report")
    paths = report.figures(cases, targets, passes, out)
    html_path = report.write_report(out, summaries, paths, scenario)
    return out, paths, html_path


def _read_png(path):
    import matplotlib.image as mpimg
    return np.asarray(mpimg.imread(path), dtype=float)


def _colourful_fraction(img):
    rgb = img[..., :3]
    return float(np.mean(rgb.max(axis=-1) - rgb.min(axis=-1) > 0.25))


def test_fixture_follows_the_contract(mission):
    cases, targets, passes, summaries, _ = mission
    cols = {"t_s", "body_rate_deg_s", "pointing_error_deg", "payload_op", "slewing", "target_id",
            "theta_deg_0", "theta_deg_1", "theta_des_deg_0", "theta_des_deg_1", "artic_error_deg_0",
            "artic_error_deg_1", "array_sun_angle_deg_0", "array_sun_angle_deg_1", "power_coeff",
            "illumination", "power_w", "dod", "lat_deg", "lon_deg", "wheel_momentum_nms"}
    for df in cases.values():
        assert cols <= set(df.columns)
    art = cases["sun_track"]
    steps = np.abs(np.diff(np.unwrap(art["theta_deg_0"].to_numpy(), period=360.0)))
    assert np.allclose(steps[steps > 1e-9], _step_multiple(steps[steps > 1e-9]))
    assert 0.5 < summaries["sun_track"]["pointing_error_2sigma_deg"] < 0.8
    assert art["body_rate_deg_s"].max() > 1.45 and (art["illumination"] == 0).any()
    assert len(passes) >= 5 and len(targets) >= 100


def _step_multiple(x):
    return STEP_DEG * np.round(x / STEP_DEG)


def test_default_window_is_an_hour_with_several_complete_passes(mission):
    cases, _, passes, _, _ = mission
    a, b = report.default_window(cases["sun_track"], passes)
    assert b - a == pytest.approx(3600.0)
    t = cases["sun_track"]["t_s"]
    assert t.iloc[0] <= a and b <= t.iloc[-1]
    inside = (passes["start_s"] >= a) & (passes["end_s"] <= b)
    assert inside.sum() >= 3
    # Without a pass table it falls back on the payload-operation spans.
    a2, b2 = report.default_window(cases["sun_track"], None)
    assert b2 - a2 == pytest.approx(3600.0)
    # A run shorter than the window is shown whole.
    short = cases["sun_track"].iloc[:1200]
    assert report.default_window(short, passes) == (0.0, 1199.0)


def test_figures_are_written_and_not_trivial(rendered):
    _, paths, _ = rendered
    assert set(paths) == {"rate_pointing_fixed", "rate_pointing_sun_track", "articulation", "power_dod",
                          "ground_track"}
    for key, path in paths.items():
        assert path.exists() and path.suffix == ".png", key
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", key
        assert path.stat().st_size > 30_000, key
        img = _read_png(path)
        assert img.shape[0] > 400 and img.shape[1] > 800, key
        assert img[..., :3].std() > 0.05, key                     # not one flat colour
        assert np.mean(img[..., :3].min(axis=-1) < 0.9) > 0.02, key  # real ink on the page
        assert _colourful_fraction(img) > 0.003, key               # coloured lines and bands drawn


def test_figures_with_explicit_window_and_a_single_fixed_case(mission, tmp_path):
    cases, targets, passes, _, _ = mission
    paths = report.figures({"fixed": cases["fixed"]}, targets, passes, tmp_path, window=(1000.0, 3000.0))
    assert "articulation" not in paths                       # nothing articulates
    assert {"rate_pointing_fixed", "power_dod", "ground_track"} <= set(paths)
    assert all(p.exists() for p in paths.values())
    # Arbitrary case names, a per-case pass table, no targets.
    paths = report.figures({"my case": cases["sun_track"]}, None, {"my case": passes}, tmp_path / "b")
    assert "articulation" in paths and paths["rate_pointing_my case"].name == "fig_rate_pointing_my_case.png"


def test_figures_reject_bad_input(mission, tmp_path):
    cases, targets, passes, _, _ = mission
    with pytest.raises(ValueError, match="power_coeff"):
        report.figures({"fixed": cases["fixed"].drop(columns=["power_coeff"])}, targets, passes, tmp_path)
    with pytest.raises(ValueError, match="window"):
        report.figures(cases, targets, passes, tmp_path, window=(100.0, 100.0))
    with pytest.raises(ValueError):
        report.figures({}, targets, passes, tmp_path)


def test_report_is_self_contained(rendered, mission):
    out, paths, html_path = rendered
    _, _, _, summaries, _ = mission
    assert html_path == out / "report.html"
    text = html_path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    # Every figure embedded, byte for byte, as a data URI; nothing else referenced.
    uris = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", text)
    assert len(uris) == len(paths)
    assert {base64.b64decode(u) for u in uris} == {p.read_bytes() for p in paths.values()}
    for attr in re.findall(r"""(?:src|href)\s*=\s*['"]([^'"]*)""", text):
        assert attr.startswith("data:") or attr.startswith("#"), attr
    assert "<link" not in text and "<script" not in text and "@import" not in text and "url(" not in text
    # The summary table: both cases side by side; a 2 h run is not compared with the paper's 24 h.
    assert "Fixed arrays" in text and "Sun-tracking arrays" in text
    assert "A run of 2.00 h" in text and "2.00 h simulated" in text
    assert "0.55°" not in text and "Acceptance checks" not in text and "FAIL" not in text
    fmt = f"{summaries['sun_track']['pointing_error_2sigma_deg']:.3f}°"
    assert fmt in text
    # The resolved scenario, collapsible and escaped.
    assert "<details>" in text and "&quot;alt_km&quot;: 525.0" in text
    assert "&lt;script&gt;" in text


def test_a_24_h_report_stands_beside_the_paper(mission, tmp_path):
    _, _, _, summaries, scenario = mission
    day = {n: {**s, "sim_duration_s": 86400.0} for n, s in summaries.items()}
    text = report.write_report(tmp_path, day, {}, scenario).read_text(encoding="utf-8")
    assert "Our 24 h run beside the paper" in text
    assert "0.55°" in text and "0.62°" in text and "1.13×" in text
    assert "Acceptance checks" in text and "PASS" in text and "FAIL" in text


def test_a_diverged_or_interrupted_case_is_said_first(mission, tmp_path):
    _, _, _, summaries, scenario = mission
    cases = {"fixed": {**summaries["fixed"], "status": "interrupted", "interrupted": True},
             "sun_track": {"status": "diverged", "divergence": "non-finite body rate at t = 812 s",
                           "max_body_rate_deg_s": None}}
    text = report.write_report(tmp_path, cases, {}, scenario, notes=["no target was visible"]).read_text()
    body = text[text.index("<main>"):]
    assert body.index("DIVERGED") < body.index("INTERRUPTED") < body.index("<h2>Summary")
    assert "non-finite body rate at t = 812 s" in body and "no target was visible" in body
    assert "0.000 °/s" not in body                     # an undefined metric is not shown as a zero


def test_report_with_missing_values_and_extra_keys(tmp_path):
    summaries = {"sun_track": {"pointing_error_2sigma_deg": float("nan"), "slew_count": 3,
                               "dod_max": None, "custom_metric": 1.5, "sim_duration_s": 86400.0}}
    path = report.write_report(tmp_path, summaries, {}, None)
    text = path.read_text(encoding="utf-8")
    assert "custom_metric" in text and "No figures." in text and "n/a" in text


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed (Debian: apt-get install chromium)")
def test_report_renders_in_headless_chromium(rendered, tmp_path):
    _, _, html_path = rendered
    shot = tmp_path / "shot.png"
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
           "--hide-scrollbars", "--virtual-time-budget=5000", f"--user-data-dir={tmp_path / 'profile'}",
           f"--screenshot={shot}", "--window-size=1200,2000", html_path.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert shot.exists(), f"no screenshot (rc {proc.returncode}): {proc.stderr[-2000:]}"
    img = _read_png(shot)
    assert img.shape[0] == 2000 and img.shape[1] == 1200
    rgb = img[..., :3]
    assert rgb.std() > 0.05                                     # not blank / one colour
    assert len(np.unique((rgb[::4, ::4] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    assert np.mean(rgb.min(axis=-1) < 0.6) > 0.01               # text, table rules
    assert _colourful_fraction(img) > 0.001                     # the embedded figures decoded
