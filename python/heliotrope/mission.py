"""The main job: a mission run of a scenario, one case or the fixed-vs-articulating comparison.

A scenario is a TOML file (see ``examples/scenarios/sample_mission.toml``, the
embedded default) or the equivalent nested dict. :func:`validate` reports
every problem in it at once as :class:`heliotrope.ConfigError` (each with its
path from the scenario root), before anything runs. A run whose state leaves
its physical bounds stops with :class:`heliotrope.DivergenceError`, whose
``result`` holds what was recorded up to there.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import pathlib
import shutil
import sys
import time
import tomllib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from heliotrope._native import ConfigError, DivergenceError
from heliotrope import telemetry_file
from heliotrope._native import mission as _mission

if TYPE_CHECKING:
    import pandas as pd

CASES = ("fixed", "sun_track")

SUMMARY_KEYS = (
    "pointing_error_2sigma_deg", "pointing_error_max_deg", "array_sun_angle_mean_deg",
    "power_coefficient_mean_sunlit", "energy_generated_wh", "dod_max", "dod_min", "payload_duty_cycle",
    "slew_count", "max_body_rate_deg_s", "max_slew_rate_deg_s", "attitude_knowledge_error_2sigma_deg",
    "estimator_3sigma_containment", "array_steps", "wheel_momentum_max_nms", "sim_duration_s", "wall_time_s",
    "pointing_knowledge_error_2sigma_deg", "pointing_control_error_2sigma_deg", "pointing_error_2sigma_sunlit_deg",
    "pointing_error_2sigma_eclipse_deg", "dod_max_after_first_orbit", "drive_missed_steps", "drive_torque_max_nm",
    "joint_substeps_mean",
)


class _Table:
    """A :class:`MissionResult` table field: set to a DataFrame or to numpy arrays by column, read
    as a DataFrame, built (and kept) on first read, so that a run whose tables are only written
    out (``heliotrope run``) never imports pandas; :meth:`MissionResult.columns` reads it as set."""

    def __init__(self, to_frame: Callable[[Any], Any]):
        self._to_frame = to_frame

    def __set_name__(self, owner, name: str) -> None:
        self._key = f"_{name}_table"

    def __get__(self, obj, owner=None):
        if obj is None:
            raise AttributeError(self._key)          # a field without a default
        table = obj.__dict__[self._key]
        if not hasattr(table, "iloc"):
            table = obj.__dict__[self._key] = self._to_frame(table)
        return table

    def __set__(self, obj, value) -> None:
        obj.__dict__[self._key] = value


def _plain_frame(columns):
    import pandas as pd

    return pd.DataFrame(columns)


@dataclass(frozen=True)
class MissionResult:
    """One case: the ``summary.json`` metrics (``None`` where undefined),
    telemetry and the target schedule. ``divergence`` is the
    :class:`heliotrope.DivergenceError` message of a run stopped as diverged.
    ``faults`` is ``summary.json``'s list of ``{kind, target, injected_s,
    detected_s, response}``: each ``[[fault]]`` of the scenario with the
    flight software's detection of it (``detected_s`` None: not detected),
    then its other detections and mode changes (``injected_s`` None)."""

    case: str
    summary: dict
    telemetry: pd.DataFrame = _Table(telemetry_file.frame)
    targets: pd.DataFrame = _Table(_plain_frame)
    passes: pd.DataFrame = _Table(_plain_frame)
    interrupted: bool
    divergence: str | None = None
    faults: list = field(default_factory=list)
    #: The Parquet file the telemetry was streamed to (``run(telemetry_path=...)``); ``telemetry``
    #: then holds only the channels kept in memory.
    telemetry_path: pathlib.Path | None = None

    def columns(self, table: str) -> Any:
        """The table ``"telemetry"``, ``"targets"`` or ``"passes"`` as it was set: a DataFrame, or
        numpy arrays by column (read this way, no DataFrame is built)."""
        return self.__dict__[f"_{table}_table"]

    @property
    def status(self) -> str:
        """``"ok"``, ``"interrupted"`` (Ctrl-C) or ``"diverged"``."""
        return "diverged" if self.divergence else "interrupted" if self.interrupted else "ok"

    def _repr_html_(self) -> str:
        from heliotrope.metrics import result_html

        return result_html(self)


def default_scenario() -> dict:
    """The embedded sample mission as a dict."""
    return tomllib.loads(_mission.sample_mission_toml())


def load_scenario(path: str | pathlib.Path | None = None) -> dict:
    """Reads and validates a scenario file (the embedded default when ``path`` is None)."""
    if path is None:
        scenario = default_scenario()
    else:
        p = pathlib.Path(path)
        try:
            scenario = tomllib.loads(p.read_bytes().decode("utf-8"))
        except OSError as e:
            raise _config_error(str(p), f"cannot read: {e.strerror or e}") from None
        except UnicodeDecodeError as e:
            raise _config_error(str(p), f"not a UTF-8 text file (byte 0x{e.object[e.start]:02x} at offset {e.start}): "
                                        "a scenario is TOML text") from None
        except tomllib.TOMLDecodeError as e:
            raise _config_error(str(p), f"invalid TOML: {e}") from None
        except RecursionError:
            raise _config_error(str(p), "nested too deeply to read (a scenario needs a handful of levels)") from None
    validate(scenario)
    return scenario


def validate(scenario: dict) -> None:
    """Checks ``scenario`` without running it: returns None, or raises
    :class:`heliotrope.ConfigError` whose ``problems`` list every problem
    once as ``(path, message)``, the path from the scenario root
    (``spacecraft.body[2].name``, ``hw.encoder[0].joint``). Covers everything
    a run would meet: values, cross-references, schedules against the
    dynamics step, numerical stiffness, the orbit over the run and resource
    limits (each limit is stated in its message)."""
    _mission.validate(scenario)


def _config_error(path: str, message: str) -> ConfigError:
    err = ConfigError(f"1 problem in configuration:\n  {path}: {message}")
    err.problems = [(path, message)]
    return err


def run(scenario: dict | str | os.PathLike | None = None, *, hours: float | None = None, case: str | None = None,
        seed: int | None = None, progress: Callable[[float], object] | None = None,
        telemetry_path: str | pathlib.Path | None = None,
        keep_channels: Callable[[str], bool] | None = None) -> MissionResult:
    """Runs one case of ``scenario``, a dict or the path of a scenario file (default: the
    sample mission as configured).

    ``case`` overrides ``mission.arrays``; ``hours`` the duration; ``seed`` the
    master seed (a whole number in [0, 2**64)). ``progress(fraction)`` is
    called about every simulated minute, at most twenty and at least five times a second;
    an exception it raises stops the run and propagates. Ctrl-C stops the run
    cleanly: the result holds what was recorded and ``interrupted`` is True.
    Bad input raises :class:`heliotrope.ConfigError` naming the field or the
    argument; a diverged run raises :class:`heliotrope.DivergenceError` with
    ``t_s``, ``state``, ``value``, ``cause`` and ``result`` (the
    :class:`MissionResult` up to the divergence, ``status == "diverged"``).
    With ``telemetry_path`` the telemetry is written there as Parquet while the run goes (memory
    flat in the duration but for the kept channels; :mod:`heliotrope.telemetry_file`), and
    ``result.telemetry`` holds only the channels for which ``keep_channels(name)`` is true (by
    default none: the channels, no samples).
    """
    scenario = default_scenario() if scenario is None else _scenario_arg(scenario)
    hours = _hours_arg(hours)
    seed = _seed_arg(seed)
    if case is not None and not isinstance(case, str):
        raise _config_error("case", f"expected \"fixed\" or \"sun_track\", found {case!r}")
    for name, f in (("progress", progress), ("keep_channels", keep_channels)):
        if f is not None and not callable(f):
            raise _config_error(name, f"expected a function or None, found {type(f).__name__} {f!r}")
    stream = None if telemetry_path is None else telemetry_file.ParquetStream(telemetry_path, keep_channels)
    _numpy_before_the_clock()
    t0 = time.perf_counter()

    def loop_s() -> float:
        """The loop's wall time so far, its telemetry all written (the stream writes on a thread)."""
        if stream is not None:
            stream.flush()
        return time.perf_counter() - t0

    try:
        out = _mission.run_case(scenario, hours=hours, case=case, seed=seed, progress=progress, telemetry_sink=stream)
        wall_s = loop_s()
    except DivergenceError as e:
        e.result = _result(e.output, loop_s(), divergence=str(e), stream=stream)
        raise
    except BaseException:
        if stream is not None:
            stream.close()
        raise
    return _result(out, wall_s, stream=stream)


def _scenario_arg(scenario) -> dict:
    """The scenario as a dict: a path (str or path-like) is read with :func:`load_scenario`."""
    if isinstance(scenario, (str, os.PathLike)):
        return load_scenario(scenario)
    if not isinstance(scenario, dict):
        raise _config_error("scenario", f"expected a dict (a scenario table) or a scenario file's path, found {type(scenario).__name__}")
    return scenario


def _hours_arg(hours) -> float | None:
    if hours is None:
        return None
    if isinstance(hours, bool) or not isinstance(hours, numbers.Real):
        raise _config_error("hours", f"expected a number of hours, found {hours!r}")
    return float(hours)


def _seed_arg(seed) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**64:
        raise _config_error("seed", f"must be a whole number in [0, 2**64), found {seed!r}")
    return int(seed)


def _result(out: dict, wall_s: float, divergence: str | None = None,
            stream: telemetry_file.ParquetStream | None = None) -> MissionResult:
    summary = {k: _plain(v) for k, v in out["summary"].items()}
    summary["wall_time_s"] = wall_s
    telemetry = telemetry_file.typed(out["telemetry"])
    if stream is not None:
        stream.close(telemetry)
        kept = stream.kept()
        telemetry = telemetry if kept is None else kept
    faults = [{k: (_plain(v) if k.endswith("_s") and v is not None else v) for k, v in f.items()} for f in out["faults"]]
    return MissionResult(out["case"], summary, telemetry, out["targets"], out["passes"],
                         bool(out["interrupted"]), divergence, faults, None if stream is None else stream.path)


def _numpy_before_the_clock() -> None:
    """Imports numpy (the run hands its telemetry over as numpy arrays) before a run's wall clock
    starts, unless a thread is importing it already: the CLI's warm-up thread, which overlaps that
    import with the loop (``sys.modules`` holds a module from the start of its import)."""
    if "numpy" not in sys.modules:
        import numpy  # noqa: F401


def _discard(chunk: dict) -> None:
    """A telemetry sink that keeps nothing (runs wanted for their summary only)."""


def run_summary(scenario: dict | str | os.PathLike, *, hours: float | None = None, seed: int | None = None) -> dict:
    """The ``summary.json`` metrics of one run (the Monte Carlo worker's job); the telemetry is
    dropped as it is recorded."""
    scenario = _scenario_arg(scenario)
    _numpy_before_the_clock()
    t0 = time.perf_counter()
    out = _mission.run_case(scenario, hours=_hours_arg(hours), seed=_seed_arg(seed), telemetry_sink=_discard)
    return _result(out, time.perf_counter() - t0).summary


def _plain(v: float) -> float | None:
    """A metric as JSON can hold it: undefined (NaN) and overflowed values are None."""
    v = float(v)
    return v if math.isfinite(v) else None


def write_case(result: MissionResult, out_dir: pathlib.Path) -> None:
    """Telemetry, targets and passes of one case as Parquet in ``out_dir`` (a run streamed to
    another file: that file copied, not the channels it kept in memory)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"telemetry_{result.case}.parquet"
    if result.telemetry_path is None:
        telemetry_file.write_table(path, result.columns("telemetry"))
    elif pathlib.Path(result.telemetry_path).resolve() != path.resolve():
        shutil.copyfile(result.telemetry_path, path)
    telemetry_file.write_table(out_dir / "targets.parquet", result.columns("targets"))
    telemetry_file.write_table(out_dir / f"passes_{result.case}.parquet", result.columns("passes"))


def write_summary(out_dir: pathlib.Path, results: dict[str, MissionResult], scenario: dict) -> pathlib.Path:
    """``summary.json``: ``cases`` (metrics by case name, with ``interrupted``,
    ``status`` -- ``"ok"``, ``"interrupted"`` or ``"diverged"`` --, ``faults``
    (see :class:`MissionResult`) and for a diverged case its ``divergence``
    message) and ``scenario`` (the resolved scenario). Strict JSON: undefined
    or non-finite numbers are ``null``."""
    cases = {}
    for name, r in results.items():
        cases[name] = r.summary | {"interrupted": r.interrupted, "status": r.status, "faults": list(getattr(r, "faults", []))}
        if r.divergence:
            cases[name]["divergence"] = r.divergence
    doc = _finite({"cases": cases, "scenario": scenario})
    path = out_dir / "summary.json"
    path.write_text(json.dumps(doc, indent=2, default=_json_default, allow_nan=False))
    return path


def _finite(o):
    """``o`` with every non-finite float replaced by None (JSON has no NaN or Infinity)."""
    import numpy as np

    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.ndarray):
        return _finite(o.tolist())
    return o


def _json_default(o):
    import numpy as np

    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


__all__ = ["CASES", "MissionResult", "SUMMARY_KEYS", "default_scenario", "load_scenario", "run", "run_summary",
           "validate", "write_case", "write_summary"]
