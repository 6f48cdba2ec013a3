"""Bad input never crashes, hangs or lies (issue 12, engine and API side).

One test per numbered finding, each with the outcome chosen for it: a
ConfigError naming the field (with the limit where one applies), or a
justified successful run. Crash-prone cases run in a subprocess so that a
regression fails the test instead of killing the session.
"""

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import heliotrope
from heliotrope import mission
from conftest import ROOT

SAMPLE = ROOT / "examples" / "scenarios" / "sample_mission.toml"
HOURS = 0.05


def scenario(**edits):
    """The sample mission with `edits` ({"a.b[1].c": value}; value DELETE removes the key)."""
    s = mission.default_scenario()
    for path, value in edits.items():
        node, key = _walk(s, path)
        if value is DELETE:
            del node[key]
        else:
            node[key] = value
    return s


DELETE = object()


def _walk(doc, path):
    parts = []
    for piece in path.split("."):
        name, *idx = piece.replace("]", "").split("[")
        parts.append(name)
        parts.extend(int(i) for i in idx)
    for p in parts[:-1]:
        doc = doc[p]
    return doc, parts[-1]


def problems(s, **run_args):
    """The (path, message) problems of running `s`; fails if it runs."""
    with pytest.raises(heliotrope.ConfigError) as info:
        if run_args:
            mission.run(s, **run_args)
        else:
            mission.validate(s)
    return info.value.problems


def assert_names(probs, path, *words):
    hits = [m for p, m in probs if p == path]
    assert hits, f"{path} not among {probs}"
    for w in words:
        assert any(w in m for m in hits), f"{w!r} not in {hits}"


def py(code: str, timeout=120, **kw):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, **kw)


# 1. A sensor rate with a zero period (remainder by zero in the loop).
def test_1_sensor_rate_beyond_the_clock_is_a_config_error():
    assert_names(problems(scenario(**{"hw.fine_sun_sensor.rate_hz": 1e12})), "hw.fine_sun_sensor.rate_hz", "at most 1000000")


# 2. Resources bounded before allocation, limits stated.
def test_2_resources_are_bounded_with_the_limit_in_the_message():
    assert_names(problems(scenario(), hours=1e9), "hours", "at most 8784 h")
    assert_names(problems(scenario(**{"targets.count": 1.2e8})), "targets.count", "[1, 10000]")
    # 24 h of 1 kHz telemetry is 26 GiB: refused before anything is allocated.
    fast = scenario(**{"rates.dynamics_hz": 1000.0, "rates.telemetry_hz": 1000.0})
    assert_names(problems(fast), "mission.duration_h", "GiB", "limit of 1 GiB")
    # 10,000 targets over 24 h: pass planning bounded too.
    assert_names(problems(scenario(**{"targets.count": 10000})), "targets.count", "visibility evaluations")


# 3. Self-referencing and deeply nested input.
def test_3_self_referencing_dict_is_a_config_error_not_a_segfault():
    res = py("""
        import heliotrope
        from heliotrope import mission
        d = {}; d["body"] = d
        try:
            heliotrope.Spacecraft.from_dict(d)
        except heliotrope.ConfigError as e:
            print("OK", e.problems[0][1])
        s = {"mission": {}}; s["mission"]["x"] = s
        try:
            mission.validate(s)
        except heliotrope.ConfigError as e:
            print("OK", e.problems[0][1])
    """)
    assert res.returncode == 0 and res.stdout.count("OK nested more than 64 levels") == 2, res.stdout + res.stderr


def test_3_toml_nested_5000_levels_is_a_config_error(tmp_path):
    for name, text in [("arrays.toml", "x = " + "[" * 5000 + "]" * 5000 + "\n"),
                       ("tables.toml", "x = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n"),
                       ("dotted.toml", "[" + ".".join(["a"] * 5000) + "]\nx = 1\n")]:
        (tmp_path / name).write_text(text)
    res = py(f"""
        import pathlib, heliotrope
        from heliotrope import mission
        for f in sorted(pathlib.Path({str(tmp_path)!r}).glob("*.toml")):
            for load in (mission.load_scenario, heliotrope.Spacecraft.from_toml):
                try:
                    load(f)
                except heliotrope.ConfigError as e:
                    print("OK", f.name, e.problems[0])
    """)
    assert res.returncode == 0 and res.stdout.count("OK") == 6, res.stdout + res.stderr


# 4. Silent divergence: the cases are found at validation, and what is left is watched.
@pytest.mark.parametrize("edits, path, words", [
    ({"hw.reaction_wheel[0].viscous_friction_nm_s_rad": 0.01}, "hw.reaction_wheel[0].viscous_friction_nm_s_rad",
     ("J / c", "at most 2.000e-2 s", "at least 50 Hz")),
    ({"spacecraft.wheel[0].spin_inertia_kg_m2": 2e-10}, "hw.reaction_wheel[0].viscous_friction_nm_s_rad",
     ("spacecraft.wheel[0].spin_inertia_kg_m2",)),
    ({"initial.wheel_speed_rpm": [float("nan"), 0.0, 0.0, 0.0]}, "initial.wheel_speed_rpm[0]", ("finite",)),
    ({"initial.wheel_speed_rpm": [0.0, float("inf"), 0.0, 0.0]}, "initial.wheel_speed_rpm[1]", ("finite",)),
    ({"initial.q_bi": [float("nan"), 0.0, 0.0, 1.0]}, "initial.q_bi[0]", ("finite",)),
    ({"initial.q_bi": [0.0, 0.0, float("inf"), 1.0]}, "initial.q_bi[2]", ("finite",)),
    ({"initial.omega_b_deg_s": [1e4, 0.0, 0.0]}, "initial.omega_b_deg_s", ("1000 deg/s",)),
])
def test_4_diverging_inputs_are_config_errors(edits, path, words):
    assert_names(problems(scenario(**edits)), path, *words)


def sail(area_m2=1e4, offset_m=1000.0):
    """A valid scenario whose bus carries a 1 km offset solar sail: a real spin-up the wheels cannot hold."""
    return scenario(**{"spacecraft.body[0].plate[2].area_m2": area_m2,
                       "spacecraft.body[0].plate[2].center_m": [offset_m, offset_m, 0.0]})


def test_4_a_run_that_diverges_stops_with_divergence_error_and_valid_json(tmp_path):
    with pytest.raises(heliotrope.DivergenceError) as info:
        mission.run(sail(), hours=HOURS)
    e = info.value
    assert e.state == "body rate [deg/s]" and e.value > 1000.0 and 0.0 < e.t_s < HOURS * 3600
    assert "t = " in str(e) and "disturbance" in e.cause
    r = e.result
    assert r.status == "diverged" and r.divergence == str(e)
    assert len(r.telemetry) > 0 and r.telemetry["body_rate_deg_s"].max() <= 1000.0
    path = mission.write_summary(tmp_path, {r.case: r}, sail())

    def strict(token):
        raise ValueError(f"non-JSON number {token}")
    doc = json.loads(path.read_text(), parse_constant=strict)
    case = doc["cases"][r.case]
    assert case["status"] == "diverged" and case["interrupted"] is False and "diverged at t" in case["divergence"]


def test_4_summary_json_uses_null_for_undefined_metrics(tmp_path):
    r = mission.run(hours=HOURS)
    undefined = r.summary | {"pointing_error_2sigma_deg": None}
    r = mission.MissionResult(r.case, undefined | {"energy_generated_wh": float("inf")}, r.telemetry, r.targets, r.passes,
                              False)
    doc = json.loads(mission.write_summary(tmp_path, {"x": r}, {"a": float("nan")}).read_text(),
                     parse_constant=lambda t: pytest.fail(t))
    assert doc["cases"]["x"]["pointing_error_2sigma_deg"] is None and doc["cases"]["x"]["status"] == "ok"
    assert doc["cases"]["x"]["energy_generated_wh"] is None and doc["scenario"]["a"] is None


# 5. Everything a run would meet is found by validation, with its path.
@pytest.mark.parametrize("edits, path, words", [
    ({"initial.theta_deg": [float("nan"), 0.0, 0.0, 0.0]}, "initial.theta_deg[0]", ("finite",)),
    ({"mission.epoch": "1800-01-01T00:00:00Z"}, "mission.epoch", ("1957-2056",)),
    ({"mission.epoch": "3000-01-01T00:00:00Z"}, "mission.epoch", ("1957-2056",)),
    ({"mission.epoch": "2040-01-01T00:00:00Z"}, "mission.epoch", ("IGRF-14 covers",)),
    ({"orbit": {"tle": ["1 garbage", "2 garbage"]}}, "orbit.tle", ("TLE",)),
    ({"spacecraft.wheel": [], "fsw_spacecraft.wheel": [], "initial.wheel_speed_rpm": DELETE, "hw.reaction_wheel": DELETE},
     "fsw_spacecraft.wheel", ("at least 3 reaction wheels",)),
    # The flight software allocates torque with its own model of the wheels.
    ({f"fsw_spacecraft.wheel[{i}].axis": axis for i, axis in enumerate([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0],
                                                                         [1.0, -1.0, 0.0]])},
     "fsw_spacecraft.wheel", ("do not span three dimensions",)),
    ({"fsw.nav.gyro_arw_deg_rt_h": "x"}, "fsw.nav.gyro_arw_deg_rt_h", ("expected a number",)),
    ({"fsw.cycle_hz": 5.0}, "fsw.cycle_hz", ("rates.fsw_hz",)),
    ({"fsw.nav.star_tracker": [{}]}, "fsw.nav.star_tracker", ("knows 1 star-tracker head", "[hw] has 2")),
    # One cable-wrap limit per array of the flight software's model (2 here), or one for all.
    ({"fsw.articulation.travel_limit_deg": [1.0, 2.0, 3.0]}, "fsw.articulation.travel_limit_deg", ("expected one value or 2", "found 3")),
    ({"initial.wheel_speed_rpm": [20000.0, 0.0, 0.0, 0.0]}, "initial.wheel_speed_rpm[0]", ("speed limit of 12000",)),
    ({"spacecraft.body[0].mass_kg": 1e300}, "spacecraft.body[0].mass_kg", ("at most 1e6",)),
    ({"spacecraft.body[1].joint.child_com_m": [-1e308, 0.0, 0.0]}, "spacecraft.body[1].joint.child_com_m", ("1000 m",)),
])
def test_5_validation_finds_what_the_run_would_meet(edits, path, words):
    assert_names(problems(scenario(**edits)), path, *words)


@pytest.mark.parametrize("normal", [[1e308, 0.0, 0.0], [-1e308, 1e308, 0.0]])
def test_5_huge_plate_normal_is_a_direction(normal):
    """Justified success: a normal is a direction, normalised on load (scaled first, so 1e308 does not overflow)."""
    base = mission.run(hours=HOURS).summary
    r = mission.run(scenario(**{"spacecraft.body[0].plate[0].normal": normal}), hours=HOURS)
    assert r.status == "ok" and all(v is None or math.isfinite(v) for v in r.summary.values())
    if normal[1] == 0.0:  # the same direction as the sample's +X plate: the same run
        assert r.summary["pointing_error_2sigma_deg"] == base["pointing_error_2sigma_deg"]


# 6. Hangs: rates, counts, and Ctrl-C in the native loops.
def test_6_dynamics_rate_and_counts_are_bounded():
    assert_names(problems(scenario(**{"rates.dynamics_hz": 1e7})), "rates.dynamics_hz", "at most 1000 Hz")
    wheel = {"name": "w", "axis": [1.0, 0.0, 0.0], "spin_inertia_kg_m2": 1e-4}
    t0 = time.perf_counter()
    many = scenario(**{"spacecraft.wheel": [dict(wheel, name=f"w{i}") for i in range(10_000)]})
    assert_names(problems(many), "spacecraft.wheel", "at most 32 wheels")
    body = {"name": "b", "mass_kg": 1.0, "inertia_kg_m2": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]],
            "joint": {"parent": "bus", "kind": "revolute", "axis": [1.0, 0, 0], "position_m": [0, 0, 0], "child_com_m": [0, 0, 0]}}
    bodies = mission.default_scenario()["spacecraft"]["body"][:1] + [dict(body, name=f"b{i}") for i in range(1000)]
    assert_names(problems(scenario(**{"spacecraft.body": bodies})), "spacecraft.body", "at most 64 bodies")
    assert time.perf_counter() - t0 < 10.0


def test_6_settings_that_would_make_one_cycle_endless_are_refused():
    """A vanishing slew margin made every slew last forever: the planner predicted the orbit over it each cycle (found by the fuzzer)."""
    assert_names(problems(scenario(**{"fsw.guidance.slew_margin": 5e-324})), "fsw.guidance", "180 deg slew", "longer than 7200 s")
    assert_names(problems(scenario(**{"fsw.guidance.lookahead_s": 3e11})), "fsw.guidance.lookahead_s", "[0, 3600]")


def test_6_progress_and_ctrl_c_are_serviced_however_slow_the_steps():
    """At 1 kHz a simulated minute is 60,000 steps (seconds of wall time): the progress callback (and so Ctrl-C) still comes every 0.2 s."""
    s = scenario(**{"rates.dynamics_hz": 1000.0})
    calls = []

    def progress(f):
        calls.append(time.perf_counter())
        if len(calls) > 10:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        mission.run(s, hours=1.0, progress=progress)
    gaps = [b - a for a, b in zip(calls[1:], calls[2:])]
    assert max(gaps) < 1.0, gaps


MISSION_LOOP = """
r = mission.run(mission.default_scenario(), hours=24.0, progress=lambda f: print("go", flush=True))
print("stopped", r.interrupted, r.status, r.summary["sim_duration_s"] > 0)
"""
PROPAGATOR = """
from heliotrope.dynamics import State
sc = heliotrope.Spacecraft.reference()
print("go", flush=True)
try:
    heliotrope.dynamics.propagate(sc, State(q_bi=[0, 0, 0, 1], omega_b=[0.01, 0, 0]), 1e9, dt_s=0.1)
except KeyboardInterrupt:
    print("stopped True interrupted True")
"""


@pytest.mark.parametrize("code", [MISSION_LOOP, PROPAGATOR], ids=["mission", "propagate"])
def test_6_ctrl_c_stops_the_native_loops(code):
    """The mission loop returns what it recorded; the propagator under `heliotrope demo` raises KeyboardInterrupt."""
    proc = subprocess.Popen([sys.executable, "-c", "import heliotrope\nfrom heliotrope import mission\n" + code], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "go"
    time.sleep(0.5)
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert time.perf_counter() - t0 < 5.0 and proc.returncode == 0, out + err
    assert "stopped True interrupted True" in out, out + err


def test_6_propagate_rejects_bad_durations_and_sample_counts():
    from heliotrope.dynamics import State
    sc = heliotrope.Spacecraft.reference()
    s = State(q_bi=[0, 0, 0, 1], omega_b=[0.0, 0, 0])
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="duration_s"):
            heliotrope.dynamics.propagate(sc, s, bad)
    with pytest.raises(ValueError, match="samples must be at most"):
        heliotrope.dynamics.propagate(sc, s, 1.0, samples=10**9)


def test_6_an_unstable_rk4_step_is_named_with_its_time_and_step():
    # A 1e6 N m/rad hinge under a 10 g panel (mode about 2e4 rad/s) at dt_s = 0.1 s: before, "mass
    # matrix is not positive definite" from the overflowed state; the craft itself is sound.
    from heliotrope.dynamics import State
    d = heliotrope.Spacecraft.reference().to_dict()
    d["body"][1]["joint"]["stiffness_nm_rad"] = 1e6
    d["body"][1]["mass_kg"] = 0.01
    d["body"][1]["inertia_kg_m2"] = [[1e-5, 0, 0], [0, 1e-5, 0], [0, 0, 1e-5]]
    sc = heliotrope.Spacecraft.from_dict(d)
    s = State(omega_b=[0.01, 0, 0], theta=[0.01, 0.0])
    with pytest.raises(ValueError, match=r"non-finite in the RK4 step ending at t = 0\.\d+ s \(dt_s = 0\.1 s\): the step is unstable"):
        heliotrope.dynamics.propagate(sc, s, 10.0, method="rk4", dt_s=0.1)
    assert np.all(np.isfinite(heliotrope.dynamics.propagate(sc, s, 0.01, method="rk4", dt_s=1e-5).omega_b))


# 7. Inconsistent rates.
def test_7_rates_must_fit_the_dynamics_step_and_the_flight_software():
    assert_names(problems(scenario(**{"hw.gyro.rate_hz": 1000.0})), "hw.gyro.rate_hz", "not a multiple of the base step 0.1 s")
    # A gyro faster than the flight software would have samples the filter never integrates.
    assert_names(problems(scenario(**{"rates.dynamics_hz": 20.0, "hw.gyro.rate_hz": 20.0})), "hw.gyro.rate_hz", "0.1 s")
    slow = scenario(**{f"rates.{k}": 0.001 for k in ("dynamics_hz", "fsw_hz", "telemetry_hz", "environment_hz")})
    probs = problems(slow)
    assert_names(probs, "hw.gyro.rate_hz", "base step 1000 s")
    assert_names(probs, "fsw.control.natural_frequency_hz", "rates.fsw_hz")
    # A run shorter than one telemetry period records nothing: refused.
    assert_names(problems(scenario(**{"rates.telemetry_hz": 0.01}), hours=0.001), "hours", "record nothing")


# 8. No follow-on errors, uniform full paths.
def test_8_one_problem_is_reported_once_without_follow_ons():
    probs = problems(scenario(**{"spacecraft.body[0].mass_kg": "heavy"}))
    assert probs == [("spacecraft.body[0].mass_kg", "expected a number, found a string")]
    probs = problems(scenario(**{"spacecraft.body[0].name": 5}))
    assert probs == [("spacecraft.body[0].name", "expected a string, found an integer")]
    probs = problems(scenario(**{"rates.dynamics_hz": "fast"}))
    assert probs == [("rates.dynamics_hz", "expected a number, found a string")]
    probs = problems(scenario(**{"rates.dynamics_hz": -1.0}))
    assert [p for p, _ in probs] == ["rates.dynamics_hz"]


def test_8_paths_are_full_and_uniform():
    assert_names(problems(scenario(**{"spacecraft.body[2].name": "array_py"})), "spacecraft.body[2].name", "duplicate")
    assert_names(problems(scenario(**{"hw.encoder[0].joint": "nope"})), "hw.encoder[0].joint", "no appendage named 'nope'")
    assert_names(problems(scenario(**{"hw.array_drive[1].joint": "array_py"})), "hw.array_drive[1].joint", "already driven")
    assert_names(problems(scenario(**{"hw.gyro.name": "gps"})), "hw.gps.name", "duplicate component name")
    assert_names(problems(scenario(**{"spacecraft.wheel[1].name": "rw1"})), "spacecraft.wheel[1].name", "duplicate")


def test_8_independent_problems_are_all_listed_once():
    probs = problems(scenario(**{"mission.arrays": "sideways", "orbit.alt_km": 50.0, "targets.gap_s": -5.0,
                                 "hw.gyro.arw_deg_rt_h": -1.0}))
    assert sorted(p for p, _ in probs) == ["hw.gyro.arw_deg_rt_h", "mission.arrays", "orbit.alt_km", "targets.gap_s"]


# 10. Other tracebacks and swallowed errors (API side).
def test_10_binary_scenario_file_names_the_file(tmp_path):
    f = tmp_path / "image.toml"
    f.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(heliotrope.ConfigError) as info:
        mission.load_scenario(f)
    assert info.value.problems[0][0] == str(f) and "not a UTF-8 text file" in info.value.problems[0][1]


def test_10_an_exception_in_progress_propagates():
    # Reports come at most every 0.05 s of wall time: an hour gives several before it ends.
    def progress(f):
        if f > 0.0:
            raise ZeroDivisionError("from the callback")
    with pytest.raises(ZeroDivisionError, match="from the callback"):
        mission.run(hours=1.0, progress=progress)


@pytest.mark.parametrize("arg, value", [("seed", -1), ("seed", 2**64), ("seed", 1.5), ("seed", True), ("hours", "x"),
                                        ("hours", float("nan")), ("hours", -1.0), ("case", "sideways"), ("case", 3),
                                        ("progress", 5), ("keep_channels", "all")])
def test_10_run_arguments_are_checked_by_name(arg, value):
    assert [p for p, _ in problems(mission.default_scenario(), **{arg: value})] == [arg]


def test_10_a_scenario_is_a_dict_or_a_file_path():
    # A path is read as load_scenario reads it (a missing file is named); anything else is refused by name.
    assert mission.run(str(SAMPLE), hours=HOURS).summary["sim_duration_s"] == pytest.approx(HOURS * 3600.0)
    assert [p for p, _ in problems(str(SAMPLE.with_name("missing.toml")), hours=HOURS)] == [str(SAMPLE.with_name("missing.toml"))]
    assert [p for p, _ in problems(5, hours=HOURS)] == ["scenario"]


@pytest.mark.parametrize("edits, path", [({"targets.seed": 7.9}, "targets.seed"), ({"targets.seed": -1}, "targets.seed"),
                                         ({"mission.seed": 0.5}, "mission.seed"), ({"targets.gap_s": -1.0}, "targets.gap_s"),
                                         ({"targets.min_pass_s": -1.0}, "targets.min_pass_s")])
def test_10_no_silent_truncation_or_clamping(edits, path):
    assert [p for p, _ in problems(scenario(**edits))] == [path]


def test_10_unquoted_toml_datetime_epoch_is_read_as_the_same_epoch(tmp_path):
    text = SAMPLE.read_text().replace('epoch = "2025-06-21T00:00:00Z"', "epoch = 2025-06-21T00:00:00Z")
    assert text != SAMPLE.read_text()
    (tmp_path / "s.toml").write_text(text)
    s = mission.load_scenario(tmp_path / "s.toml")
    quoted = mission.run(hours=HOURS).summary
    unquoted = mission.run(s, hours=HOURS).summary
    assert {k: v for k, v in unquoted.items() if k != "wall_time_s"} == {k: v for k, v in quoted.items() if k != "wall_time_s"}
    # An offset is applied; a date alone is midnight UTC.
    for value, same in [("2025-06-21T02:00:00+02:00", True), ("2025-06-21", True), ("2025-06-21T00:00:01Z", False)]:
        (tmp_path / "o.toml").write_text(text.replace("epoch = 2025-06-21T00:00:00Z", f"epoch = {value}"))
        r = mission.run(mission.load_scenario(tmp_path / "o.toml"), hours=HOURS).summary
        assert (r["pointing_error_2sigma_deg"] == quoted["pointing_error_2sigma_deg"]) == same, value


# 11. Dawn-dusk geometry at midnight LTAN: the filter no longer starts from eclipse noise.
def test_11_ltan_zero_starts_the_filter_on_the_star_tracker():
    r = mission.run(scenario(**{"orbit.ltan_h": 0.0}), hours=1.0)
    assert r.summary["attitude_knowledge_error_2sigma_deg"] < 0.2, r.summary
    assert r.summary["estimator_3sigma_containment"] > 0.95, r.summary
    assert r.telemetry["knowledge_error_deg"].iloc[5:].max() < 1.0


def test_validate_is_public_and_passes_the_sample():
    assert mission.validate(mission.default_scenario()) is None
    assert "validate" in mission.__all__
