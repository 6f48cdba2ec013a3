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
