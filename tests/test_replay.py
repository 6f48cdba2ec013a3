"""replay.html of a real short compare: self-contained, drawn by headless Chromium
with no request and no console error, moving with its timeline."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import tomllib

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import heliotrope
from cdp import Browser, chromium
from heliotrope import hw, interchange, mission, replay
from heliotrope.cli import app
from heliotrope.replay import craft, data

HOURS = 1.2          # long enough for #t=3600
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def compare(tmp_path_factory):
    """Both cases of the sample mission, written as `heliotrope compare` does (figures aside)."""
    scenario = mission.default_scenario()
    results = {c: mission.run(scenario, hours=HOURS, case=c) for c in mission.CASES}
    out = tmp_path_factory.mktemp("replay")
    for r in results.values():
        mission.write_case(r, out)
    mission.write_summary(out, results, scenario)
    telemetry = {n: r.telemetry for n, r in results.items()}
    path = replay.write_replay(out, telemetry, results["sun_track"].targets, scenario)
    return scenario, telemetry, results["sun_track"].targets, path


def _png(data: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return np.asarray(mpimg.imread(io.BytesIO(data), format="png"), dtype=float)[..., :3]


def _embedded(path):
    text = path.read_text(encoding="utf-8")
    start = text.index('<script type="application/json" id="replay-data">') + len('<script type="application/json" id="replay-data">')
    return text, json.loads(text[start:text.index("</script>", start)])


# --------------------------------------------------------------------------- the file


def test_replay_is_one_offline_file(compare):
    _, telemetry, _, path = compare
    text, doc = _embedded(path)
    assert path.name == "replay.html" and text.startswith("<!DOCTYPE html>")
    # Nothing referenced: no src/href, no stylesheet or module import, every request forbidden by CSP.
    assert not re.findall(r"""\s(?:src|href)\s*=""", text)
    assert "<link" not in text and "@import" not in text
    assert "default-src 'none'" in text
    # three.js bundled with its licence notice; the pinned version is the vendored one.
    assert "Copyright 2010-2026 Three.js Authors" in text and "SPDX-License-Identifier: MIT" in text
    lock = json.loads((ROOT / "python/heliotrope/replay/vendor/package-lock.json").read_text())
    assert lock["packages"]["node_modules/three"]["version"] == "0.187.0"
    assert set(doc["cases"]) == set(telemetry)
    for name, case in doc["cases"].items():
        t = np.frombuffer(base64.b64decode(case["state"]["t_s"]), dtype="<f4")
        assert case["stride"] == 1 and t.size == len(telemetry[name])     # short runs keep every sample
        assert case["events"]["passes"] and case["events"]["slews"] and case["events"]["eclipse"]


def test_a_24h_compare_stays_under_15_mb(compare, tmp_path):
    """Size depends only on the sample count: each case's telemetry tiled out to 24 h at 1 Hz."""
    scenario, telemetry, targets, _ = compare
    n = len(next(iter(telemetry.values()))) - 1
    long = {}
    for name, df in telemetry.items():
        reps = int(np.ceil(86400 / n))
        tiled = pd.concat([df.iloc[:n]] * reps, ignore_index=True).iloc[:86401]
        tiled["t_s"] = np.arange(len(tiled), dtype=float)
        long[name] = tiled
    path = replay.write_replay(tmp_path, long, targets, scenario)
    size_mb = path.stat().st_size / 1e6
    assert size_mb < 15.0, size_mb
    _, doc = _embedded(path)
    assert all(c["n"] <= 20001 and c["stride"] == 5 for c in doc["cases"].values())


def test_decimation_keeps_spikes_and_event_edges(compare):
    scenario, telemetry, _, _ = compare
    df = telemetry["sun_track"].copy()
    spike = int(np.flatnonzero(df["payload_op"].to_numpy())[100])       # mid-pass: errors ~0.05 deg around it
    df.loc[spike, "pointing_error_deg"] = 77.0
    case = data.pack_case(df, "sun_track", heliotrope.interchange.epoch_utc(scenario), max_samples=500, max_buckets=300)
    assert case["stride"] == int(np.ceil(len(df) / 500))
    hi = np.frombuffer(base64.b64decode(case["charts"]["channels"]["pointing_error_deg"]["max"]), dtype="<f4")
    t_b = np.frombuffer(base64.b64decode(case["charts"]["t"]), dtype="<f4")
    k = np.searchsorted(t_b, df["t_s"].iloc[spike], side="right") - 1
    assert hi.size == 300 and hi[k] == pytest.approx(77.0) and np.all(hi[k - 2:k] < 1.0)
    ops = df["payload_op"].to_numpy()
    starts = df["t_s"].to_numpy()[np.flatnonzero(np.diff(ops.astype(int)) == 1) + 1]
    assert [p[0] for p in case["events"]["passes"] if p[0] > 0] == pytest.approx(list(starts))
    moon = np.array([np.frombuffer(base64.b64decode(case["state"][f"moon_gcrf_{a}"]), dtype="<f4") for a in "xyz"])
    assert np.allclose(np.linalg.norm(moon, axis=0), 1.0, atol=1e-5)


def test_craft_geometry_from_the_scenario():
    g = craft.craft_geometry(mission.default_scenario())
    by = {b["name"]: b for b in g["bodies"]}
    names = [b["name"] for b in g["bodies"]]
    bus = by["bus"]
    assert bus["parent"] == -1 and bus["boxes"] == [{"center_m": [0.0, 0.0, 0.0], "size_m": [0.6, 0.6, 0.8]}]
    # Each array: a drive joint moved by theta_deg_<j>, a flexible hinge by flex_deflection_deg_<j>.
    for j, side in enumerate(("py", "my")):
        drive, panel = by[f"array_{side}"], by[f"array_{side}_panel"]
        assert drive["parent"] == 0 and drive["axis"] == [1.0, 0.0, 0.0] and drive["drive_of"] == j
        assert drive["hinge_of"] is None and not drive["panels"]          # the yoke: no plates, drawn as a rod
        assert panel["parent"] == names.index(f"array_{side}") and panel["drive_of"] == -1
        assert panel["hinge_of"] == [j, 1.0] and panel["rest_deg"] == 0.0
        cells = [p for p in panel["panels"] if p["cells"]]
        assert len(cells) == 1 and cells[0]["normal"] == [0.0, 0.0, 1.0]
        assert cells[0]["length_m"] * cells[0]["width_m"] == pytest.approx(0.5)
        assert cells[0]["u"] == [0.0, 1.0 if side == "py" else -1.0, 0.0]
    s = mission.default_scenario()
    assert np.allclose(g["payload_axis_b"], interchange.payload_axis_b(s), atol=1e-12)   # misaligned +Z
    assert [h["name"] for h in g["star_trackers"]] == ["st_a", "st_b"]
    for head, spec in zip(g["star_trackers"], s["hw"]["star_tracker"]):
        assert np.allclose(head["boresight_b"], np.asarray(spec["boresight_b"]) / np.linalg.norm(spec["boresight_b"]))
        assert head["sun_keepout_deg"] == craft.STAR_TRACKER_DEFAULTS["sun_keepout_deg"]
    # A tree without plates (rods to the CoMs), two star-tracker heads, a misaligned payload.
    deep = tomllib.loads((ROOT / "examples/spacecraft/deep_tree.toml").read_text())
    g = craft.craft_geometry({"spacecraft": deep, "fsw_spacecraft": "truth",
                              "hw": {"payload": {"boresight_b": [0, 2, 0]},
                                     "star_tracker": [{"name": "st_a", "boresight_b": [0, 0, -2]},
                                                      {"boresight_b": [1, 0, 0], "sun_keepout_deg": 30.0}]}})
    names = [b["name"] for b in g["bodies"]]
    assert g["bodies"][names.index("array_py_outer")]["parent"] == names.index("array_py")
    assert [b["drive_of"] for b in g["bodies"]] == [-1, *range(len(names) - 1)]   # "truth": every joint an appendage
    assert all(not b["boxes"] and not b["panels"] for b in g["bodies"])
    assert g["payload_axis_b"] == [0.0, 1.0, 0.0]
    a, b = g["star_trackers"]
    assert a["name"] == "st_a" and a["boresight_b"] == [0.0, 0.0, -1.0] and a["sun_keepout_deg"] == 40.0
    assert b["name"] == "star_tracker[1]" and b["sun_keepout_deg"] == 30.0


def test_star_tracker_defaults_are_the_hw_models():
    """The page's keep-out rule with STAR_TRACKER_DEFAULTS flips exactly where the Rust model's does."""
    d = craft.STAR_TRACKER_DEFAULTS
    bore = np.array(d["boresight_b"])
    side = np.array([1.0, 0.0, 0.0])
    at = lambda deg: np.cos(np.radians(deg)) * bore + np.sin(np.radians(deg)) * side  # noqa: E731
    far = -bore
    rho = 0.3
    cases = [  # (sun, nadir, moon) -> status (0 valid, 1 Sun, 2 Earth, 3 Moon)
        (at(d["sun_keepout_deg"] - 0.1), far, far, 1), (at(d["sun_keepout_deg"] + 0.1), far, far, 0),
        (far, at(np.degrees(rho) + d["earth_limb_keepout_deg"] - 0.1), far, 2),
        (far, at(np.degrees(rho) + d["earth_limb_keepout_deg"] + 0.1), far, 0),
        (far, far, at(d["moon_keepout_deg"] - 0.1), 3), (far, far, at(d["moon_keepout_deg"] + 0.1), 0),
    ]
    out = hw.sample_star_tracker(None, np.tile([0.0, 0.0, 0.0, 1.0], (len(cases), 1)), [c[0] for c in cases],
                                 [c[1] for c in cases], rho, 1, moon_b=[c[2] for c in cases])
    assert list(out["status"]) == [c[3] for c in cases]
    assert np.allclose(out["c_bs"][:, 2], bore)


# --------------------------------------------------------------------------- the command


def test_replay_command_on_an_output_directory(compare, tmp_path):
    _, _, _, path = compare
    out = tmp_path / "run"
    shutil.copytree(path.parent, out)
    (out / "replay.html").unlink()
    res = CliRunner().invoke(app, ["replay", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "replay.html").stat().st_size > 1e6
    for case in mission.CASES:
        assert (out / f"orbit_{case}.oem").exists() and (out / f"attitude_{case}.aem").exists()
        assert (out / f"{case}.czml").exists()
    # Bad directories: exit 2 with the reason, no traceback.
    said = lambda r: " ".join(r.output.split())  # noqa: E731  (rich wraps long lines)
    res = CliRunner().invoke(app, ["replay", str(tmp_path / "nowhere")])
    assert res.exit_code == 2 and "no such directory" in said(res)
    (tmp_path / "empty").mkdir()
    res = CliRunner().invoke(app, ["replay", str(tmp_path / "empty")])
    assert res.exit_code == 2 and "summary.json" in said(res)
    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.json").write_text((out / "summary.json").read_text())
    for case in mission.CASES:
        pd.read_parquet(out / f"telemetry_{case}.parquet").drop(columns=["q_bi_eta", "sun_gcrf_x"]).to_parquet(
            old / f"telemetry_{case}.parquet")
    res = CliRunner().invoke(app, ["replay", str(old)])
    assert res.exit_code == 2 and "q_bi_eta" in said(res) and "sun_gcrf_x" in said(res)
    assert "Traceback" not in res.output and res.exception is None or isinstance(res.exception, SystemExit)


# --------------------------------------------------------------------------- in the browser


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if chromium() is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    b = Browser(tmp_path_factory.mktemp("chromium"), width=1400, height=900)
    yield b
    b.close()


def _canvas(b: Browser) -> np.ndarray:
    box = b.evaluate("(() => { const r = document.getElementById('scene').getBoundingClientRect();"
                     " return [r.left, r.top, r.width, r.height]; })()")
    x, y, w, h = (int(round(v)) for v in box)
    return _png(b.screenshot())[y:y + h, x:x + w]


def _fresh(browser: Browser, compare, fragment: str) -> str:
    """Clears the event log and opens the compare's replay at ``#fragment``; returns the page URL."""
    url = compare[3].resolve().as_uri()
    browser.events.clear()
    browser.open(f"{url}#{fragment}")
    return url


def test_replay_in_headless_chromium(compare, browser):
    b = browser
    url = _fresh(b, compare, "t=0")
    b.pump(1.0)
    assert b.evaluate("heliotropeReplay.time") == 0.0
    img0 = _canvas(b)
    b.open(url + "#t=3600")
    b.pump(1.0)
    assert b.evaluate("heliotropeReplay.time") == 3600.0
    img1 = _canvas(b)

    # Every request the page made, logged: only its own document, twice (the two loads).
    requests = b.requests()
    assert requests and all(r == url for r in requests), requests
    assert b.errors() == []

    # The 3D view is drawn: many colours, real contrast, and it depends on the time.
    for img in (img0, img1):
        assert img.shape[0] > 400 and img.shape[1] > 700
        rgb = (img * 255).astype(np.uint8).reshape(-1, 3)
        colours, counts = np.unique(rgb[::7], axis=0, return_counts=True)
        assert len(colours) > 200                                  # shading, not flat fills
        modal = colours[np.argmax(counts)] / 255.0
        features = np.max(np.abs(img - modal), axis=-1) > 0.1     # visibly unlike the commonest colour
        assert features.mean() > 0.01, features.mean()
    assert np.mean(np.abs(img0 - img1)) > 0.02

    # Playing advances the time (a real click on the play button), pausing stops it.
    box = b.evaluate("(() => { const r = document.getElementById('play').getBoundingClientRect();"
                     " return [r.left + r.width / 2, r.top + r.height / 2]; })()")
    clock0 = b.evaluate("document.getElementById('clock').textContent")
    b.click(*box)
    b.pump(1.5)
    assert b.evaluate("heliotropeReplay.playing")
    t_play = b.evaluate("heliotropeReplay.time")
    assert t_play > 3600.0 + 1.0      # 60x by default (a slow frame advances at most 0.25 s x 60)
    assert b.evaluate("document.getElementById('clock').textContent") != clock0
    b.click(*box)
    b.pump(0.3)
    t_paused = b.evaluate("heliotropeReplay.time")
    b.pump(0.5)
    assert b.evaluate("heliotropeReplay.time") == t_paused
    assert b.errors() == []


def test_every_view_and_control_renders_without_errors(compare, browser):
    b = browser
    url = _fresh(b, compare, "t=1800&case=fixed")
    assert b.evaluate("document.querySelector('#case-group button.on').textContent") == "Fixed arrays"
    shots = []
    for view in ("follow", "earth", "sun"):
        b.evaluate(f"document.querySelector('#view-group [data-view={view}]').click()")
        b.pump(0.4)
        shots.append(_canvas(b))
    assert all(np.mean(np.abs(shots[i] - shots[j])) > 0.01 for i, j in ((0, 1), (1, 2), (0, 2)))
    frames = b.evaluate("heliotropeReplay.frames")
    b.evaluate("document.getElementById('split').click()")
    b.evaluate("document.getElementById('window').value = '600'; document.getElementById('window').dispatchEvent(new Event('change'))")
    b.evaluate("location.hash = 't=2500'")
    b.pump(0.5)
    assert b.evaluate("heliotropeReplay.time") == 2500.0
    assert b.evaluate("document.querySelectorAll('#tags .tag').length") == 2     # the two cases, side by side
    assert b.evaluate("heliotropeReplay.frames") > frames
    # Scrubbing: the range input sets the time.
    b.evaluate("const s = document.getElementById('scrub'); s.value = '1000'; s.dispatchEvent(new Event('input'))")
    b.pump(0.3)
    assert b.evaluate("heliotropeReplay.time") == 1000.0
    assert b.errors() == [] and all(r == url for r in b.requests())


def test_page_geometry_matches_the_telemetry(compare, browser, tmp_path):
    """The page's own frame chain, read back through heliotropeReplay.probe on a decimated file
    (every 8th sample kept): the ground point under the interpolated orbit and the turning Earth
    is the run's lat/lon within 3e-4 deg (the page's R3(a) P and float32 positions: < 35 m), and at
    the kept samples the payload axis and array angles are the telemetry's."""
    scenario, telemetry, targets, _ = compare
    path = replay.write_replay(tmp_path, {"sun_track": telemetry["sun_track"]}, targets, scenario, max_samples=600)
    b = browser
    b.open(path.resolve().as_uri() + "#t=0")
    df = telemetry["sun_track"]
    stride = int(np.ceil(len(df) / 600))
    assert stride == 8
    off_grid = np.arange(3, len(df) - 8, 97)
    off_grid = off_grid[off_grid % stride != 0]
    probes = b.evaluate(f"{json.dumps(off_grid.astype(float).tolist())}.map((t) => heliotropeReplay.probe(t))")
    lat = np.array([p["lat_deg"] for p in probes])
    lon = np.array([p["lon_deg"] for p in probes])
    assert np.max(np.abs(lat - df["lat_deg"].to_numpy()[off_grid])) < 3e-4
    assert np.max(np.abs((lon - df["lon_deg"].to_numpy()[off_grid] + 180) % 360 - 180)) < 3e-4
    alt = np.array([p["alt_km"] for p in probes])
    assert np.all((alt > 500.0) & (alt < 580.0)), (alt.min(), alt.max())   # 525 km SSO over the ellipsoid
    on_grid = np.arange(0, len(df), stride)[::9]
    probes = b.evaluate(f"{json.dumps(on_grid.astype(float).tolist())}.map((t) => heliotropeReplay.probe(t))")
    q = df[["q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta"]].to_numpy()[on_grid]
    e, eta = q[:, :3], q[:, 3:]
    # C_BI^T z for C_BI = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x: the true payload axis in GCRF.
    z = interchange.payload_axis_b(scenario)
    want = ((eta**2 - np.sum(e * e, 1, keepdims=True)) * z + 2 * e * (e @ z)[:, None]
            + 2 * eta * np.cross(e, z))
    got = np.array([p["payload_gcrf"] for p in probes])
    assert np.max(np.degrees(np.arccos(np.clip(np.sum(got * want, 1), -1, 1)))) < 1e-3
    theta = np.array([p["theta_deg"] for p in probes])
    assert np.allclose(theta, df[["theta_deg_0", "theta_deg_1"]].to_numpy()[on_grid], atol=1e-4)
    # Drive joints at theta_deg_<j>, the flexible hinges at flex_deflection_deg_<j> (rest angle 0).
    for j, side in enumerate(("py", "my")):
        drive = np.array([p["joint_deg"][f"array_{side}"] for p in probes])
        hinge = np.array([p["joint_deg"][f"array_{side}_panel"] for p in probes])
        assert np.allclose(drive, df[f"theta_deg_{j}"].to_numpy()[on_grid], atol=1e-4)
        assert np.allclose(hinge, df[f"flex_deflection_deg_{j}"].to_numpy()[on_grid], atol=1e-6)
        assert np.ptp(hinge) > 0                                   # the panels do bend
    assert b.errors() == []
