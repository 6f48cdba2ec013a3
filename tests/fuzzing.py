"""Mutation fuzzing of the scenario and spacecraft loaders and of the mission run.

Each mutant is a pure function of (seed, index): 1 to 3 random mutations of
the sample mission (run for 0.05 h), of a reference spacecraft (loaded and
its dynamics evaluated), of the sample mission's TOML text (loaded from a
file) or of the run's arguments. Mutants run in worker subprocesses (a crash
must not take the fuzzer with it; one per core), each with a 60 s limit.

Outcomes, by category:

* accepted: ``config_error`` (a ConfigError whose problems all have a path;
  ``named`` counts those naming the mutated field or one inside it),
  ``finished`` (a run with finite metrics and a body rate within 1000 deg/s,
  or a spacecraft that loads with finite dynamics), ``diverged``
  (``heliotrope.DivergenceError``);
* failures, which must all be 0: ``panic`` (a Rust panic, reported as an
  internal error), ``crash`` (the worker died on a signal), ``hang`` (over
  60 s), ``traceback`` (any other exception), ``bad_success`` (success with
  non-finite metrics or a body rate above 1000 deg/s).

``python -m tests.fuzzing --mutants 5000`` runs a campaign and prints the
counts (``make fuzz``); ``--show I`` prints mutant I's mutations.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import pathlib
import random
import select
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter
from dataclasses import dataclass, field

ROOT = pathlib.Path(__file__).resolve().parents[1]
SPACECRAFT_FILES = [ROOT / "examples" / "spacecraft" / "reference.toml", ROOT / "examples" / "spacecraft" / "deep_tree.toml"]
SAMPLE = ROOT / "examples" / "scenarios" / "sample_mission.toml"
HW_DEFAULTS = ROOT / "crates" / "hw" / "defaults.toml"
FSW_CONFIG_DOC = ROOT / "crates" / "fsw" / "src" / "config.rs"
HOURS = 0.05
HANG_S = 60.0
MAX_BODY_RATE_DEG_S = 1000.0
ACCEPTED = ("config_error", "finished", "diverged")
FAILURES = ("panic", "crash", "hang", "traceback", "bad_success")

SPECIAL_NUMBERS = [0, 0.0, -0.0, 1, -1, 0.5, -1e-300, 1e-300, 5e-324, 1e300, -1e300, 1e308, -1e308,
                   float("inf"), float("-inf"), float("nan"), 2**31, 2**53 + 1, 2**63, -(2**63), 2**64, 10**30, -(10**30)]
SPECIAL_STRINGS = ["", " ", "x", "nan", "inf", "-1", "1e999", "bus", "array_py", "rw1", "sun_track", "fixed",
                   "\u00e9\u00e8\u4e2d", "\x00", "a" * 10_000, "2025-13-45T99:99:99Z", "1800-01-01T00:00:00Z",
                   "[[body]]", "{", "}"]
TOML_TOKENS = ["[", "]", "[[", "]]", "{", "}", "=", "\"", "'", ",", ".", "#", "\n", "nan", "inf", "-inf", "1e999",
               "0x", "\\u0000", "\x00", "\xff", "a.b.c", "2025-06-21T00:00:00Z", "[" * 200, "{a=" * 100]


@dataclass
class Mutant:
    """What to run: a target, its document (or text) and the run arguments."""

    index: int
    target: str  # "scenario" | "spacecraft" | "text"
    doc: object
    mutations: list[str] = field(default_factory=list)
    paths: list[str] = field(default_factory=list)
    run_args: dict = field(default_factory=dict)


def _path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _nodes(doc, parts=()):
    """Every (parts, value) in the tree, containers included (the root excluded)."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        yield parts + (k,), v
        yield from _nodes(v, parts + (k,))


def _get(doc, parts):
    for p in parts:
        doc = doc[p]
    return doc


def _new_value(rng: random.Random, old, names: list[str]):
    """A replacement for ``old``: special, scaled, retyped or structural."""
    r = rng.random()
    if isinstance(old, bool):
        return rng.choice([not old, 1, 0, "true", None])
    if isinstance(old, (int, float)) and r < 0.75:
        choice = rng.random()
        if choice < 0.4:
            return rng.choice(SPECIAL_NUMBERS)
        if choice < 0.7:
            return old * 10.0 ** rng.randint(-12, 12) * rng.choice([1, 1, -1])
        if choice < 0.85:
            return -old if old else rng.uniform(-1e3, 1e3)
        return float(old) if isinstance(old, int) else (int(old) if math.isfinite(old) else 0)
    if isinstance(old, str) and r < 0.75:
        return rng.choice(SPECIAL_STRINGS + names + [old + old, old[:-1], old.upper()])
    if isinstance(old, list) and r < 0.75:
        choice = rng.random()
        if choice < 0.2:
            return []
        if choice < 0.45 and old:
            return old[: rng.randrange(len(old))] + old[rng.randrange(len(old)) + 1:]
        if choice < 0.65 and old:
            return old + [copy.deepcopy(rng.choice(old))] * rng.choice([1, 1, 2, 50])
        if choice < 0.8:
            return old + [rng.choice(SPECIAL_NUMBERS + SPECIAL_STRINGS[:4])]
        return [old]
    if isinstance(old, dict) and r < 0.75:
        d = dict(old)
        if d and rng.random() < 0.6:
            d.pop(rng.choice(list(d)))
        else:
            d[rng.choice(["typo", "extra_field", "name", "rate_hz", "mass_kg"])] = rng.choice(SPECIAL_NUMBERS[:8])
        return d
    return rng.choice([None, {}, [], "?", 0, float("nan"), [1, 2, 3], {"a": 1}, True, [[0.0] * 3] * 3])


def _known_keys() -> list[tuple[tuple, object]]:
    """Optional keys a scenario may set, with their documented defaults: every
    `[hw.*]` key of crates/hw/defaults.toml, every `[fsw.*]` key of the FSW
    configuration's doc block, and the initial-state keys."""
    keys = []
    for kind, table in tomllib.loads(HW_DEFAULTS.read_text())["hw"].items():
        for k, v in (table[0] if isinstance(table, list) else table).items():
            keys.append((("hw", kind, k), v))
    section = None
    in_block = False
    for line in FSW_CONFIG_DOC.read_text().splitlines():
        if not line.startswith("//!"):
            continue
        text = line[3:].strip()
        if text.startswith("```"):
            in_block = text == "```toml"
            continue
        if not in_block:
            continue
        if text.startswith("[["):
            section = None  # target tables are not optional keys
        elif text.startswith("[fsw"):
            section = tuple(text.strip("[]").split("."))
        elif "=" in text and section:
            k, v = text.split("#")[0].split("=", 1)
            try:
                value = tomllib.loads(f"v = {v.strip()}")["v"]
            except tomllib.TOMLDecodeError:
                value = 1.0
            keys.append((section + (k.strip(),), value))
    keys += [(("initial", "q_bi"), [0.0, 0.0, 0.0, 1.0]), (("initial", "theta_deg"), [0.0, 0.0]),
             (("orbit", "tle"), ["1 25544U 98067A   20194.88612269 -.00002218  00000-0 -31515-4 0  9992",
                                 "2 25544  51.6461 221.2784 0001413  89.1723 280.4612 15.49507896236008"])]
    return keys


KNOWN_KEYS = _known_keys()


def _set_known_key(rng: random.Random, doc, m: Mutant) -> None:
    """Sets a documented optional key (absent from the sample, or not) to its default or a mutation of it."""
    parts, default = rng.choice(KNOWN_KEYS)
    node, real = doc, []
    for p in parts[:-1]:
        nxt = node.get(p)
        real.append(p)
        if isinstance(nxt, list) and nxt and isinstance(nxt[0], dict):
            k = rng.randrange(len(nxt))
            nxt, real = nxt[k], real + [k]
        if not isinstance(nxt, dict):
            nxt = {}
            node[p] = nxt
        node = nxt
    parts = tuple(real) + parts[-1:]
    value = default if rng.random() < 0.3 else _new_value(rng, default, [])
    node[parts[-1]] = value
    m.mutations.append(f"{_path(parts)} := {value!r}"[:120])
    m.paths.append(_path(parts))


def _mutate_tree(rng: random.Random, doc, m: Mutant) -> None:
    nodes = list(_nodes(doc))
    names = [v for _, v in nodes if isinstance(v, str) and len(v) < 40]
    parts, old = rng.choice(nodes)
    parent = _get(doc, parts[:-1])
    key = parts[-1]
    if isinstance(parent, dict) and rng.random() < 0.12:
        del parent[key]
        m.mutations.append(f"delete {_path(parts)}")
    else:
        new = _new_value(rng, old, names)
        if new is None and isinstance(parent, dict):
            del parent[key]
            m.mutations.append(f"delete {_path(parts)}")
        else:
            parent[key] = new
            shown = repr(new) if len(repr(new)) < 80 else repr(new)[:77] + "..."
            m.mutations.append(f"{_path(parts)} = {shown}")
    m.paths.append(_path(parts))


def _mutate_text(rng: random.Random, text: str, m: Mutant) -> str:
    pos = rng.randrange(len(text))
    kind = rng.random()
    if kind < 0.4:
        n = rng.randint(1, 40)
        m.mutations.append(f"text: delete {n} chars at {pos}")
        return text[:pos] + text[pos + n:]
    token = rng.choice(TOML_TOKENS)
    m.mutations.append(f"text: insert {token[:20]!r} at {pos}")
    return text[:pos] + token + text[pos:]


def make_mutant(seed: int, index: int) -> Mutant:
    """Mutant ``index`` of campaign ``seed`` (a pure function of both)."""
    from heliotrope import mission

    rng = random.Random(f"{seed}/{index}")
    kind = rng.random()
    n = rng.choice([1, 1, 2, 3])
    if kind < 0.08:
        text = SAMPLE.read_text()
        m = Mutant(index, "text", None)
        for _ in range(n):
            text = _mutate_text(rng, text, m)
        m.doc = text
        return m
    if kind < 0.25:
        path = rng.choice(SPACECRAFT_FILES)
        m = Mutant(index, "spacecraft", tomllib.loads(path.read_text()))
        m.mutations.append(f"spacecraft {path.name}")
    else:
        m = Mutant(index, "scenario", mission.default_scenario())
    for _ in range(n):
        if m.target == "scenario" and rng.random() < 0.25:
            _set_known_key(rng, m.doc, m)
        else:
            _mutate_tree(rng, m.doc, m)
    if m.target == "scenario" and rng.random() < 0.05:
        arg = rng.choice(["hours", "seed", "case"])
        m.run_args[arg] = rng.choice(SPECIAL_NUMBERS + ["x", None, True])
        if arg == "hours" and m.run_args[arg] is None:  # the scenario's own duration: keep it short
            m.doc.setdefault("mission", {})["duration_h"] = HOURS
        m.mutations.append(f"run({arg}={m.run_args[arg]!r})")
        m.paths.append(arg)
    return m


def _names_field(problems, paths) -> bool:
    text = " ".join(f"{p} {msg}" for p, msg in problems)
    return any(p and (p in text or any(q.startswith(p) or p.startswith(q) for q, _ in problems if q)) for p in paths)


def _finite_summary(summary: dict) -> str | None:
    for k, v in summary.items():
        if v is not None and not math.isfinite(v):
            return f"{k} = {v}"
    rate = summary.get("max_body_rate_deg_s")
    if rate is not None and rate > MAX_BODY_RATE_DEG_S:
        return f"max_body_rate_deg_s = {rate}"
    return None


def run_mutant(m: Mutant) -> dict:
    """Runs one mutant in this process; returns its category and a detail."""
    import numpy as np

    import heliotrope
    from heliotrope import mission

    try:
        if m.target == "spacecraft":
            sc = heliotrope.Spacecraft.from_dict(m.doc)
            h = heliotrope.dynamics.mass_matrix(sc, [0, 0, 0, 1], [0.0] * sc.n_joints)
            acc = heliotrope.dynamics.forward_dynamics(sc, [0, 0, 0, 1], [0.01, 0, 0], [0, 0, 0], [0.0] * sc.n_joints,
                                                       [0.0] * sc.n_joints, wheel_speed=[10.0] * sc.n_wheels)
            values = np.concatenate([h.ravel(), acc.omega_dot_b, acc.theta_ddot])
            if not np.all(np.isfinite(values)):
                return {"category": "bad_success", "detail": "non-finite mass matrix or accelerations"}
            return {"category": "finished", "detail": f"{sc.n_joints} joints"}
        if m.target == "text":
            with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False, encoding="utf-8", errors="surrogateescape") as f:
                f.write(m.doc)
            try:
                scenario = mission.load_scenario(f.name)
            finally:
                os.unlink(f.name)
        else:
            scenario = m.doc
        r = mission.run(scenario, **({"hours": HOURS} | m.run_args))
        bad = _finite_summary(r.summary)
        if bad:
            return {"category": "bad_success", "detail": bad}
        return {"category": "finished", "detail": f"{r.summary['sim_duration_s']} s"}
    except heliotrope.ConfigError as e:
        problems = list(getattr(e, "problems", []))
        if not problems or (m.target != "text" and any(not p for p, _ in problems)):
            return {"category": "traceback", "detail": f"ConfigError without a path: {e}"}
        return {"category": "config_error", "named": m.target == "text" or _names_field(problems, m.paths),
                "detail": f"{problems[0][0]}: {problems[0][1][:200]}"}
    except heliotrope.DivergenceError as e:
        return {"category": "diverged", "detail": str(e)[:300]}
    except RuntimeError as e:
        kind = "panic" if "internal error" in str(e) else "traceback"
        return {"category": kind, "detail": f"{type(e).__name__}: {str(e)[:300]}"}
    except BaseException as e:  # noqa: BLE001 -- every other outcome is a failure to classify
        kind = "panic" if type(e).__name__ == "PanicException" else "traceback"
        return {"category": kind, "detail": f"{type(e).__name__}: {str(e)[:300]}"}


def _worker(seed: int) -> None:
    """Reads mutant indices from stdin, writes one JSON result line each."""
    for line in sys.stdin:
        m = make_mutant(seed, int(line))
        out = run_mutant(m) | {"index": m.index, "mutations": m.mutations}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()


class _Worker:
    def __init__(self, seed: int):
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.proc = subprocess.Popen([sys.executable, "-m", "tests.fuzzing", "--worker", "--seed", str(seed)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, cwd=ROOT, env=env)
        self.index: int | None = None
        self.started = 0.0

    def send(self, index: int) -> None:
        self.index, self.started = index, time.monotonic()
        self.proc.stdin.write(f"{index}\n")
        self.proc.stdin.flush()

    def stop(self) -> str:
        """Ends the worker; its stderr tail."""
        self.proc.kill()
        _, err = self.proc.communicate()
        return (err or "")[-500:]


def campaign(mutants: int, seed: int = 0, workers: int = 2, start: int = 0, on_result=None) -> list[dict]:
    """Runs mutants ``start .. start + mutants`` of campaign ``seed`` on ``workers`` subprocesses."""
    todo = list(range(start, start + mutants))[::-1]
    pool = [_Worker(seed) for _ in range(max(1, workers))]
    results = []

    def record(res: dict) -> None:
        results.append(res)
        if on_result:
            on_result(res)

    for w in pool:
        if todo:
            w.send(todo.pop())
    while any(w.index is not None for w in pool):
        busy = [w for w in pool if w.index is not None]
        ready, _, _ = select.select([w.proc.stdout for w in busy], [], [], 1.0)
        for i, w in enumerate(pool):
            if w.index is None:
                continue
            if w.proc.stdout in ready:
                line = w.proc.stdout.readline()
                if line:
                    record(json.loads(line))
                    w.index = None
                else:  # the worker died
                    rc = w.proc.wait()
                    err = w.stop()
                    cat = "panic" if "panicked" in err else "crash"
                    record({"category": cat, "index": w.index, "detail": f"exit {rc}: {err}",
                            "mutations": make_mutant(seed, w.index).mutations})
                    pool[i] = w = _Worker(seed)
            elif time.monotonic() - w.started > HANG_S:
                w.stop()
                record({"category": "hang", "index": w.index, "detail": f"over {HANG_S:.0f} s",
                        "mutations": make_mutant(seed, w.index).mutations})
                pool[i] = w = _Worker(seed)
            if w.index is None and todo:
                w.send(todo.pop())
    for w in pool:
        w.stop()
    return results


def summarise(results: list[dict]) -> str:
    counts = Counter(r["category"] for r in results)
    named = sum(1 for r in results if r["category"] == "config_error" and r.get("named"))
    lines = [f"{len(results)} mutants"]
    lines += [f"  {c:<13} {counts.get(c, 0):6d}" + (f"   ({named} naming the mutated field)" if c == "config_error" else "")
              for c in ACCEPTED]
    lines += [f"  {c:<13} {counts.get(c, 0):6d}   (failure)" for c in FAILURES]
    for r in results:
        if r["category"] in FAILURES:
            lines.append(f"  FAILURE {r['category']} #{r['index']}: {r['mutations']} -> {r['detail']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mutants", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--start", type=int, default=0, help="first mutant index")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--show", type=int, help="print mutant SHOW's mutations and its outcome here")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        _worker(a.seed)
        return 0
    if a.show is not None:
        m = make_mutant(a.seed, a.show)
        print(m.target, m.mutations)
        print(run_mutant(m))
        return 0
    t0 = time.monotonic()
    done = [0]

    def progress(_res):
        done[0] += 1
        if done[0] % 250 == 0:
            print(f"  {done[0]}/{a.mutants} in {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)

    results = campaign(a.mutants, a.seed, a.workers, a.start, progress)
    print(summarise(results))
    print(f"wall time {time.monotonic() - t0:.0f} s on {a.workers} workers (seed {a.seed})")
    return 1 if any(r["category"] in FAILURES for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
