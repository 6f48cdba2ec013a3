"""Regenerates docs/replay/{pass,slew,eclipse}.png: the replay of a 2 h sample-mission
compare in headless Chromium at a sunlit payload pass, a slew and an eclipse, picked
from the run's own events.

    .venv/bin/python docs/replay/make_screenshots.py
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests"))

from cdp import Browser  # noqa: E402

from heliotrope import mission, replay  # noqa: E402

HOURS = 2.0


def _overlaps(spans, a, b):
    return any(x < b and a < y for x, y in spans)


def _sun_height(results, span) -> float:
    """Sine of the Sun's elevation at the sub-satellite point mid-pass (a well-lit ground looks best)."""
    df = results["sun_track"].telemetry
    row = df.iloc[int(df["t_s"].searchsorted((span[0] + span[1]) / 2))]
    r = row[["r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m"]].to_numpy(dtype=float)
    return float(row[["sun_gcrf_x", "sun_gcrf_y", "sun_gcrf_z"]].to_numpy(dtype=float) @ r / (r @ r) ** 0.5)


def main() -> None:
    scenario = mission.default_scenario()
    results = {c: mission.run(scenario, hours=HOURS, case=c) for c in mission.CASES}
    with tempfile.TemporaryDirectory() as tmp:
        path = replay.write_replay(tmp, {n: r.telemetry for n, r in results.items()}, results["sun_track"].targets,
                                   scenario)
        text = path.read_text(encoding="utf-8")
        start = text.index('id="replay-data">') + len('id="replay-data">')
        events = json.loads(text[start:text.index("</script>", start)])["cases"]["sun_track"]["events"]
        ecl = events["eclipse"]
        a, b, _ = max((p for p in events["passes"] if not _overlaps(ecl, p[0], p[1])), key=lambda p: _sun_height(results, p))
        s0, s1 = max((s for s in events["slews"] if not _overlaps(ecl, *s)), key=lambda s: s[1] - s[0])
        u0, u1 = events["umbra"][0]
        shots = {
            "pass": (f"t={(a + b) / 2:.0f}&case=sun_track&view=follow", None),
            "slew": (f"t={(s0 + s1) / 2:.0f}&case=sun_track&view=follow", None),
            # Across the Sun line, so the night side, the terminator and the spacecraft in the shadow show.
            "eclipse": (f"t={(u0 + u1) / 2:.0f}&case=sun_track&view=sun",
                        "heliotropeReplay.camera.position.set(-6000, -16000, 5000)"),
        }
        browser = Browser(Path(tmp) / "chromium", width=1600, height=1000)
        try:
            url = path.resolve().as_uri()
            for name, (fragment, camera) in shots.items():
                browser.open(f"{url}#{fragment}")
                if camera:
                    browser.evaluate(camera)
                browser.pump(1.0)
                (HERE / f"{name}.png").write_bytes(browser.screenshot())
                print(f"{name}: #{fragment}")
            if browser.errors():
                raise SystemExit(f"console errors: {browser.errors()}")
        finally:
            browser.close()


if __name__ == "__main__":
    main()
