"""Executable docs: the README's Python snippet runs, and the CLI demo works."""

import os
import re
import subprocess
import sys

from conftest import ROOT


def test_readme_python_snippets_run():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_readme_gives_the_two_commands():
    text = (ROOT / "README.md").read_text()
    assert "make demo" in text and "make test" in text


def test_demo_command_prints_drift():
    out = subprocess.run([sys.executable, "-m", "heliotrope", "demo", "--hours", "0.1"], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "COLUMNS": "120"})
    assert out.returncode == 0, out.stderr
    assert "RK4" in out.stdout and "DOP853" in out.stdout
    assert "Traceback" not in out.stderr
