import pathlib

import pytest

import heliotrope

ROOT = pathlib.Path(__file__).resolve().parents[1]
SPACECRAFT = ROOT / "examples" / "spacecraft"


@pytest.fixture(scope="session")
def reference():
    return heliotrope.Spacecraft.from_toml(SPACECRAFT / "reference.toml")


@pytest.fixture(scope="session")
def deep_tree():
    return heliotrope.Spacecraft.from_toml(SPACECRAFT / "deep_tree.toml")


def monte_carlo_within(hours: float) -> dict:
    """examples/scenarios/monte_carlo.toml for runs of ``hours`` (shorter than its first hour): the
    fault's start time dispersed over the run's first half instead (a fault after the run's end is
    an error)."""
    from heliotrope import mc

    s = mc.load_scenario(ROOT / "examples" / "scenarios" / "monte_carlo.toml")
    (start,) = [d for d in s["dispersion"] if d["path"] == "fault[0].start_s"]
    start.update(low=0.0, high=0.5 * hours * 3600.0)
    return s
