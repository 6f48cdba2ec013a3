"""The documentation cannot rot silently: its Python examples run, every link points at a file in
the repository, the command-line page names every command and option, and the scenario reference
names every key the sample mission, the hardware defaults and the flight-software reader know."""

from __future__ import annotations

import re
import tomllib

import pytest

from conftest import ROOT

DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


@pytest.mark.parametrize("page", [p for p in PAGES if _python_blocks(p.read_text())], ids=lambda p: p.name)
def test_the_python_examples_of_a_page_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                       # as a user would, away from the checkout
    namespace: dict = {}
    for block in _python_blocks(page.read_text()):
        exec(compile(block, str(page), "exec"), namespace)


@pytest.mark.parametrize("page", [ROOT / "README.md", *PAGES, *sorted((DOCS / "api").glob("*.md"))],
                         ids=lambda p: p.name)
def test_links_point_inside_the_repository(page):
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+://", target) or target.startswith("#"):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        assert path.exists(), f"{page.name} links to {target}, which does not exist"
        assert ROOT in path.parents, f"{page.name} links outside the repository: {target}"


def test_the_readme_names_no_file_outside_the_repository():
    text = (ROOT / "README.md").read_text()
    assert "../" not in text and "shared/seed" not in text and "DESIGN.md" not in text


def test_the_command_line_page_names_every_command_and_option():
    import typer.main

    from heliotrope.cli import app

    text = (DOCS / "cli.md").read_text()
    group = typer.main.get_command(app)
    for name, command in group.commands.items():
        assert f"## `heliotrope {name}`" in text, name
        section = text.split(f"## `heliotrope {name}`")[1].split("\n## ")[0]
        for param in command.params:
            if param.hidden or param.name == "help":
                continue
            for opt in param.opts:
                if opt.startswith("--"):
                    assert opt.split("/")[0] in section, f"{name}: {opt}"


def _keys(doc, prefix=""):
    """(table path, key) of every leaf of a TOML document, array indices dropped."""
    for k, v in doc.items():
        if isinstance(v, dict):
            yield from _keys(v, f"{prefix}{k}.")
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                yield from _keys(x, f"{prefix}{k}.")
        else:
            yield prefix.rstrip("."), k


def _fsw_keys():
    """The keys of the documented [fsw] block in the flight-software reader."""
    text = (ROOT / "crates" / "fsw" / "src" / "config.rs").read_text()
    block = text.split("//! ```toml")[1].split("//! ```")[0]
    return set(re.findall(r"^//! ([a-z_0-9]+) =", block, re.M))


def test_the_scenario_reference_names_every_key():
    text = (DOCS / "scenario.md").read_text()
    sample = tomllib.loads((ROOT / "examples" / "scenarios" / "sample_mission.toml").read_text())
    defaults = tomllib.loads((ROOT / "crates" / "hw" / "defaults.toml").read_text())
    optional_hw = {"x_axis_b", "max_momentum_nms"}          # commented out in defaults.toml
    missing = [f"{table}.{key}" for table, key in {*_keys(sample), *_keys(defaults)}
               if f"`{key}`" not in text]
    missing += [f"fsw.{key}" for key in _fsw_keys() | optional_hw if f"`{key}`" not in text]
    for table in {t for t, _ in _keys(defaults)} | {t for t, _ in _keys(sample)}:
        head = table.split(".")[0]
        assert f"`[{head}" in text or f"[[{head}" in text, table
    assert not missing, f"undocumented scenario keys: {missing}"
