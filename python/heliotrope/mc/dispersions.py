"""Dispersions: the ``[[dispersion]]`` tables of a campaign scenario, checked, sampled per run
seed and applied to the scenario.

Kinds (parameters may be scalars or arrays of the value's shape):

* ``normal``: ``mean + sigma z`` (``mean`` defaults to the nominal value);
* ``offset_normal``: ``nominal + mean + sigma z`` (``mean`` defaults to 0);
* ``scale_normal``: ``nominal * (mean + sigma z)`` (``mean`` defaults to 1);
* ``uniform``: uniform on ``[low, high)``; ``offset_uniform``: ``nominal + U[low, high)``;
* ``integer``: an integer uniform on ``[low, high]`` (inclusive), e.g. a seed;
* ``choice``: one of ``values`` (optionally ``weights``), taken whole.

Numeric kinds act element-wise on arrays (``elementwise = false``: one draw
for the whole array); ``symmetric = true`` keeps a square matrix symmetric.
A datetime (``mission.epoch``, a TOML datetime or an ISO 8601 string) takes
``offset_normal``/``offset_uniform`` in seconds, or ``choice``. A key missing
from the scenario (its parent table must exist) may be dispersed when the
table gives its ``nominal`` value.

A path inside an earlier ``choice`` dispersion's value disperses a part of
whichever value the run drew (every value must hold it, with one shape): e.g.
``path = "fault"`` picks one fault list per run and a later
``path = "fault[0].start_s"`` disperses its start time; its ``nominal`` is the
drawn value's.

Run ``i``'s seed is ``run_seed`` ``(campaign_seed, i)``; each dispersion
draws from its own stream of that seed, keyed by its path, so adding a
dispersion does not change the others' draws.
"""

from __future__ import annotations

import copy
import dataclasses
import datetime as _dt
import json
import zlib
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from heliotrope.mc.errors import config_error
from heliotrope.mc.paths import MISSING, format_keys, parse_path, resolve, set_value

_KIND_FIELDS = {
    "normal": ({"sigma"}, {"mean"}),
    "offset_normal": ({"sigma"}, {"mean"}),
    "scale_normal": ({"sigma"}, {"mean"}),
    "uniform": ({"low", "high"}, set()),
    "offset_uniform": ({"low", "high"}, set()),
    "integer": ({"low", "high"}, set()),
    "choice": ({"values"}, {"weights"}),
}
_COMMON_FIELDS = {"path", "kind", "nominal", "elementwise", "symmetric", "note"}


def is_number(x: Any) -> bool:
    """A real number (not a bool)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _numeric_shape(x: Any) -> tuple[int, ...] | None:
    """Shape of a number or a rectangular nested list of numbers, else None."""
    if is_number(x):
        return ()
    if isinstance(x, (list, tuple)) and x:
        shapes = {_numeric_shape(e) for e in x}
        if len(shapes) == 1 and None not in shapes:
            return (len(x), *shapes.pop())
    return None


def _as_datetime(x: Any) -> _dt.datetime | None:
    if isinstance(x, _dt.datetime):
        return x
    if isinstance(x, str):
        try:
            return _dt.datetime.fromisoformat(x)
        except ValueError:
            return None
    return None


@dataclasses.dataclass(frozen=True)
class Dispersion:
    """One ``[[dispersion]]`` table, checked against the scenario."""

    index: int
    path: str
    keys: tuple
    kind: str
    nominal: Any
    params: Mapping[str, Any]
    elementwise: bool = True
    symmetric: bool = False
    #: For a path inside an earlier ``choice``: that dispersion's path, and the keys from there.
    within: str | None = None
    sub_keys: tuple = ()

    @property
    def stream(self) -> int:
        """The key of this dispersion's random stream within a run's seed."""
        return zlib.crc32(self.path.encode())

    def sample(self, seed: int, nominal: Any = None) -> Any:
        """The dispersed value for a run with this seed (a plain Python value like the nominal);
        ``nominal`` replaces the table's (the value drawn for a ``within`` dispersion)."""
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(self.stream,))))
        p = self.params
        nominal = self.nominal if nominal is None else nominal
        if self.kind == "choice":
            values = p["values"]
            return copy.deepcopy(values[int(rng.choice(len(values), p=p.get("weights")))])
        if self.kind == "integer":
            return int(rng.integers(p["low"], p["high"], endpoint=True))
        nominal_dt = _as_datetime(nominal) if not is_number(nominal) else None
        if nominal_dt is not None:
            x0, shape = 0.0, ()
        else:
            x0 = np.asarray(nominal, dtype=float)
            shape = x0.shape
        draw_shape = shape if self.elementwise else ()
        if self.kind in ("normal", "offset_normal", "scale_normal"):
            u = rng.standard_normal(draw_shape)
        else:
            u = rng.random(draw_shape)
        if self.symmetric and self.elementwise:
            u = np.triu(u) + np.triu(u, 1).T
        u = np.broadcast_to(u, shape) if shape else u
        if self.kind == "normal":
            x = np.asarray(p.get("mean", x0), float) + p["sigma"] * u
        elif self.kind == "offset_normal":
            x = x0 + p.get("mean", 0.0) + p["sigma"] * u
        elif self.kind == "scale_normal":
            x = x0 * (p.get("mean", 1.0) + p["sigma"] * u)
        elif self.kind == "uniform":
            x = p["low"] + (p["high"] - p["low"]) * u
        else:  # offset_uniform
            x = x0 + p["low"] + (p["high"] - p["low"]) * u
        if nominal_dt is not None:
            t = nominal_dt + _dt.timedelta(seconds=float(x))
            if isinstance(nominal, str):
                s = t.isoformat()
                return s[:-6] + "Z" if nominal.endswith("Z") and s.endswith("+00:00") else s
            return t
        return np.asarray(x, float).tolist()


def _check_param(name: str, value: Any, shape: tuple[int, ...], where: str, problems: list, *,
                 nonneg: bool = False) -> np.ndarray | None:
    vshape = _numeric_shape(value)
    if vshape is None:
        problems.append((where, f"{name} must be a number or an array of numbers"))
        return None
    arr = np.asarray(value, dtype=float)
    try:
        np.broadcast_shapes(arr.shape, shape)
        if len(arr.shape) > len(shape) or np.broadcast_shapes(arr.shape, shape) != shape:
            raise ValueError
    except ValueError:
        problems.append((where, f"{name} has shape {list(arr.shape)}, the value has shape {list(shape)}"))
        return None
    if not np.all(np.isfinite(arr)):
        problems.append((where, f"{name} must be finite"))
        return None
    if nonneg and np.any(arr < 0):
        problems.append((where, f"{name} must be >= 0"))
        return None
    return arr


#: A normal offset of a date is bounded at this many sigma when checking that it stays a date.
_DATE_SIGMAS = 8.0


def _check_date_offsets(nominal: _dt.datetime, kind: str, params: Mapping[str, Any], at: str,
                        problems: list) -> None:
    """Offsets [s] of a date dispersion must keep it a date (years 1 to 9999): ``offset_normal`` up to
    ``_DATE_SIGMAS`` sigma from its mean, ``offset_uniform`` over its whole range."""
    if kind == "offset_normal":
        field = "sigma"
        mean = float(params.get("mean", 0.0) or 0.0)
        reach = [mean - _DATE_SIGMAS * float(params["sigma"]), mean + _DATE_SIGMAS * float(params["sigma"])]
    else:
        field = "high"
        reach = [float(params["low"]), float(params["high"])]
    try:
        for offset in reach:
            nominal + _dt.timedelta(seconds=offset)
    except OverflowError:
        span = "±" + f"{_DATE_SIGMAS:g} sigma" if kind == "offset_normal" else "[low, high]"
        problems.append((f"{at}.{field}", f"offsets over {span} ({reach[0]:.3g} s to {reach[1]:.3g} s) from "
                                          f"{nominal.isoformat()} leave the calendar (years 1 to 9999)"))


def _resolve_in_values(parent: Dispersion, sub_keys: tuple) -> tuple[Any, str | None]:
    """The value at ``sub_keys`` in the first of ``parent``'s choice values, once every value holds
    one of the same kind and shape (else an error message)."""
    found = []
    for n, v in enumerate(parent.params["values"]):
        value, err = resolve(v, sub_keys)
        if err or value is MISSING:
            return None, (f"value {n} of dispersion[{parent.index}] ('{parent.path}') has no "
                          f"'{format_keys(sub_keys)}'" + (f": {err}" if err else "") + " (every value must hold it)")
        found.append(value)
    shapes = {_numeric_shape(v) if _as_datetime(v) is None else "date" for v in found}
    if len(shapes) > 1:
        return None, (f"the values of dispersion[{parent.index}] ('{parent.path}') differ in the kind or "
                      f"shape of '{format_keys(sub_keys)}'")
    return found[0], None


def parse_dispersions(scenario: Mapping[str, Any]) -> list[Dispersion]:
    """The scenario's ``[[dispersion]]`` tables, checked; raises ``ConfigError`` listing every problem."""
    raw = scenario.get("dispersion", [])
    if isinstance(raw, Mapping):
        raw = [raw]
    if not isinstance(raw, list):
        raise config_error([("dispersion", "expected an array of tables ([[dispersion]])")])
    problems: list[tuple[str, str]] = []
    out: list[Dispersion] = []
    seen: dict[tuple, int] = {}
    for i, spec in enumerate(raw):
        at = f"dispersion[{i}]"
        if not isinstance(spec, Mapping):
            problems.append((at, "expected a table"))
            continue
        n_before = len(problems)
        path = spec.get("path")
        kind = spec.get("kind")
        keys: tuple | None = None
        nominal: Any = None
        if path is None:
            problems.append((f"{at}.path", "missing (a key path such as 'hw.gyro.bias_deg_h')"))
        else:
            try:
                keys = parse_path(path)
            except ValueError as e:
                problems.append((f"{at}.path", str(e)))
        parent: Dispersion | None = None
        if keys is not None:
            parent = next((d for d in out if d.kind == "choice" and d.within is None and len(d.keys) < len(keys)
                           and keys[:len(d.keys)] == d.keys), None)
            value, err = (_resolve_in_values(parent, keys[len(parent.keys):]) if parent is not None
                          else resolve(scenario, keys))
            if keys[0] == "dispersion":
                problems.append((f"{at}.path", "cannot disperse the dispersions"))
                keys = None
            elif err:
                problems.append((f"{at}.path", f"unknown path '{path}': {err}"))
                keys = None
            elif value is MISSING:
                if "nominal" not in spec:
                    problems.append((f"{at}.path", f"unknown path '{path}': the scenario has no "
                                     f"'{keys[-1]}' there (give `nominal` to disperse a default value)"))
                    keys = None
                else:
                    nominal = spec["nominal"]
            else:
                nominal = value
            if keys is not None:
                for other, j in seen.items():
                    if parent is not None and other == parent.keys:
                        continue
                    n = min(len(other), len(keys))
                    if other[:n] == keys[:n]:
                        problems.append((f"{at}.path", f"'{path}' overlaps dispersion[{j}].path "
                                         f"'{format_keys(other)}'"))
                        keys = None
                        break
            if keys is not None:
                seen[keys] = i
        if kind not in _KIND_FIELDS:
            problems.append((f"{at}.kind", f"unknown kind {kind!r} (expected one of "
                             f"{', '.join(sorted(_KIND_FIELDS))})" if kind is not None else
                             f"missing (one of {', '.join(sorted(_KIND_FIELDS))})"))
            kind = None
        else:
            required, optional = _KIND_FIELDS[kind]
            for f in sorted(set(spec) - _COMMON_FIELDS - required - optional):
                problems.append((f"{at}.{f}", f"unknown field for kind '{kind}' (it takes "
                                 f"{', '.join(sorted(required | optional))})"))
            for f in sorted(required - set(spec)):
                problems.append((f"{at}.{f}", f"missing (kind '{kind}' needs {', '.join(sorted(required))})"))
        flags = {}
        for flag, default in (("elementwise", True), ("symmetric", False)):
            v = spec.get(flag, default)
            if not isinstance(v, bool):
                problems.append((f"{at}.{flag}", "must be true or false"))
            flags[flag] = v is True
        if kind is None or keys is None or len(problems) > n_before:
            continue
        params: dict[str, Any] = {}
        if kind == "choice":
            values = spec["values"]
            if not isinstance(values, list) or not values:
                problems.append((f"{at}.values", "must be a non-empty array"))
            else:
                params["values"] = values
            if "weights" in spec:
                w = spec["weights"]
                if (_numeric_shape(w) is None or np.ndim(w) != 1 or not isinstance(values, list)
                        or len(w) != len(values)):
                    problems.append((f"{at}.weights", "must be an array of numbers, one per value"))
                elif not np.all(np.isfinite(w)) or np.any(np.asarray(w, float) < 0) or sum(w) <= 0:
                    problems.append((f"{at}.weights", "must be finite, >= 0, with a positive sum"))
                else:
                    params["weights"] = (np.asarray(w, float) / float(np.sum(w))).tolist()
        elif kind == "integer":
            lo, hi = spec["low"], spec["high"]
            for name, v in (("low", lo), ("high", hi)):
                if not isinstance(v, int) or isinstance(v, bool):
                    problems.append((f"{at}.{name}", "must be an integer"))
            if isinstance(lo, int) and isinstance(hi, int) and not isinstance(lo, bool) and lo > hi:
                problems.append((f"{at}.high", f"must be >= low ({lo})"))
            params.update(low=lo, high=hi)
        else:
            dt = _as_datetime(nominal) if not is_number(nominal) else None
            if dt is not None:
                shape: tuple[int, ...] | None = ()
                if kind not in ("offset_normal", "offset_uniform"):
                    problems.append((f"{at}.kind", f"'{path}' is a datetime: use offset_normal or "
                                     "offset_uniform (seconds), or choice"))
            else:
                shape = _numeric_shape(nominal)
                if shape is None:
                    problems.append((f"{at}.path", f"'{path}' is {type(nominal).__name__} {nominal!r}, not a "
                                     f"number or an array of numbers: kind '{kind}' needs one (use choice)"))
            if shape is not None and len(problems) == n_before:
                if flags["symmetric"] and (len(shape) != 2 or shape[0] != shape[1]):
                    problems.append((f"{at}.symmetric", f"needs a square matrix, '{path}' has shape {list(shape)}"))
                if "sigma" in spec:
                    params["sigma"] = _check_param("sigma", spec["sigma"], shape, f"{at}.sigma", problems,
                                                   nonneg=True)
                if "mean" in spec:
                    params["mean"] = _check_param("mean", spec["mean"], shape, f"{at}.mean", problems)
                if "low" in spec:
                    params["low"] = _check_param("low", spec["low"], shape, f"{at}.low", problems)
                    params["high"] = _check_param("high", spec["high"], shape, f"{at}.high", problems)
                    if params["low"] is not None and params["high"] is not None and np.any(
                            params["low"] > params["high"]):
                        problems.append((f"{at}.high", "must be >= low"))
                if dt is not None and len(problems) == n_before:
                    _check_date_offsets(dt, kind, params, at, problems)
        if len(problems) == n_before:
            out.append(Dispersion(index=i, path=path, keys=keys, kind=kind, nominal=copy.deepcopy(nominal),
                                  params=params, elementwise=flags["elementwise"], symmetric=flags["symmetric"],
                                  within=None if parent is None else parent.path,
                                  sub_keys=() if parent is None else keys[len(parent.keys):]))
    if problems:
        raise config_error(problems)
    return out


def run_seed(campaign_seed: int, run_id: int) -> int:
    """Run ``run_id``'s seed: a pure function of (campaign seed, run id), in [0, 2**63)."""
    if int(campaign_seed) < 0 or int(run_id) < 0:
        raise ValueError("campaign seed and run id must be >= 0")
    ss = np.random.SeedSequence(int(campaign_seed), spawn_key=(int(run_id),))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def sample_run(dispersions: Iterable[Dispersion], seed: int) -> dict[str, Any]:
    """Every dispersed value ``{path: value}`` of the run with this seed, in the tables' order (a
    ``within`` dispersion after the choice it disperses a part of, with that value's nominal)."""
    out: dict[str, Any] = {}
    for d in dispersions:
        if d.within is None:
            out[d.path] = d.sample(seed)
        else:
            # The drawn choice shows its dispersed part too (as recorded with the run).
            out[d.path] = d.sample(seed, resolve(out[d.within], d.sub_keys)[0])
            set_value(out[d.within], d.sub_keys, copy.deepcopy(out[d.path]))
    return out


def apply_sample(scenario: Mapping[str, Any], sample: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``scenario`` (without its ``dispersion`` tables) with the sampled values set.

    Truth is dispersed; the flight software keeps its nominal model: unless the
    scenario gives its own ``fsw_spacecraft``, the undispersed ``spacecraft``
    is copied there first (disperse ``fsw_spacecraft.*`` paths to change it).
    """
    out = copy.deepcopy({k: v for k, v in scenario.items() if k != "dispersion"})
    if "spacecraft" in out and "fsw_spacecraft" not in out:
        out["fsw_spacecraft"] = copy.deepcopy(out["spacecraft"])
    for path, value in sample.items():
        set_value(out, parse_path(path), copy.deepcopy(value))
    return out


def flatten(path: str, value: Any, out: dict[str, Any]) -> None:
    """The sampled value as scalar columns: ``path``, or ``path[i]``/``path[i][j]`` for arrays."""
    if isinstance(value, list) and _numeric_shape(value) is not None:
        for i, v in enumerate(value):
            flatten(f"{path}[{i}]", v, out)
    elif isinstance(value, (_dt.datetime, _dt.date, _dt.time)):
        out[path] = value.isoformat()
    elif isinstance(value, (list, dict)):
        out[path] = json.dumps(value, sort_keys=True, default=str)
    else:
        out[path] = value


__all__ = ["Dispersion", "apply_sample", "flatten", "is_number", "parse_dispersions", "run_seed", "sample_run"]
