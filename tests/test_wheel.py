"""The built wheel works without a checkout: installed into a fresh virtualenv, it writes out its
examples and runs `heliotrope compare` and a two-run `heliotrope mc` from a directory outside the
repository. `make test-wheel` (part of `make test`) builds the wheel and runs this with
HELIOTROPE_WHEEL set to it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT

WHEEL = os.environ.get("HELIOTROPE_WHEEL")
pytestmark = pytest.mark.skipif(not WHEEL, reason="needs the built wheel: run `make test-wheel`")


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh virtualenv outside the repository with the wheel (and its pinned dependencies)."""
    base = tmp_path_factory.mktemp("wheel")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    t0 = time.perf_counter()
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    "-r", str(ROOT / "requirements" / "runtime.txt"), str(Path(WHEEL).resolve())], check=True)
    print(f"installed the wheel in {time.perf_counter() - t0:.1f} s")
    work = base / "work"                       # outside the checkout: nothing of the repository is on a path
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env |= {"PATH": f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", "COLUMNS": "120"}
    return venv, work, env


def _heliotrope(installed, *args):
    venv, work, env = installed
    t0 = time.perf_counter()
    res = subprocess.run([str(venv / "bin" / "heliotrope"), *args], cwd=work, env=env, capture_output=True,
                         text=True, timeout=600)
    print(f"heliotrope {' '.join(args)}: exit {res.returncode} in {time.perf_counter() - t0:.1f} s")
    assert "Traceback" not in res.stderr, res.stderr
    return res


def test_the_package_is_the_wheel_not_the_checkout(installed):
    venv, work, env = installed
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import heliotrope; print(heliotrope.__file__)"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    assert str(venv) in where and str(ROOT) not in where


def test_examples_compare_and_a_campaign_run_from_the_wheel(installed):
    _, work, _ = installed
    res = _heliotrope(installed, "examples", "ex")
    assert res.returncode == 0, res.stderr
    assert (work / "ex" / "scenarios" / "sample_mission.toml").is_file()
    assert (work / "ex" / "scenarios" / "monte_carlo.toml").is_file()
    shipped = sorted(p.relative_to(ROOT / "examples").as_posix() for p in (ROOT / "examples").rglob("*")
                     if p.is_file())
    written = sorted(p.relative_to(work / "ex").as_posix() for p in (work / "ex").rglob("*") if p.is_file())
    assert written == shipped                  # the whole examples tree, whatever it holds

    res = _heliotrope(installed, "compare", "--hours", "0.5", "--out", "demo")
    assert res.returncode == 0, res.stderr
    doc = json.loads((work / "demo" / "summary.json").read_text())
    assert set(doc["cases"]) == {"fixed", "sun_track"}
    assert (work / "demo" / "report.html").stat().st_size > 100_000     # figures embedded

    # 1 h: the scenario's fault starts inside its first hour.
    res = _heliotrope(installed, "mc", "ex/scenarios/monte_carlo.toml", "--runs", "2", "--hours", "1",
                      "--out", "mc")
    assert res.returncode == 0, res.stderr
    assert "2 runs recorded" in res.stdout and "(2 ok, 0 failed" in res.stdout
    assert (work / "mc" / "report" / "report.md").is_file()
