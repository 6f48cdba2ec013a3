"""What the replay draws of the spacecraft, read from the scenario.

Bodies come from ``[spacecraft]`` (the truth craft) as heliotrope validates
them: each body frame sits at its joint point in the parent frame and is turned
by ``+theta`` about the joint axis (``C_PK^T``, see ``heliotrope_model::kinematics``).
The telemetry gives one angle per array (its drive joint, ``theta_deg_<j>``) and
the deflection of its flexible hinges (``flex_deflection_deg_<j>``); other joints
are drawn at their rest angle. A body whose plates are the six faces of an
axis-aligned box is drawn as that box; any other plate is drawn as a rectangle
of its true area centred on ``center_m`` facing ``normal``, its long side
(2:1, the aspect of a deployable panel; the scenario gives area only) along the
direction from the joint to the plate. The ``+Z`` faces of jointed bodies are the
arrays' power faces (cells). A body without plates is drawn as a rod from its
joint to its centre of mass (``com_m``, body frame) with a ball there. Lengths
are metres, directions body-frame unit vectors.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

import heliotrope
from heliotrope.interchange import payload_axis_b

__all__ = ["STAR_TRACKER_DEFAULTS", "craft_geometry", "star_trackers"]

#: ``[hw.star_tracker]`` defaults of the keys the replay uses (``StarTrackerSpec::default`` in
#: crates/hw/src/star_tracker.rs; tests/test_replay.py checks them against the hw model).
STAR_TRACKER_DEFAULTS = {"boresight_b": [0.0, 0.0, -1.0], "sun_keepout_deg": 40.0, "earth_limb_keepout_deg": 20.0,
                         "moon_keepout_deg": 12.0}

_PANEL_ASPECT = 2.0
_MIN_OFFSET_M = 0.01


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _box(plates: list[Mapping[str, Any]]) -> dict[str, list[float]] | None:
    """The axis-aligned box whose six faces are exactly ``plates`` (centres and areas agree), if they are."""
    faces = {}
    for p in plates:
        n = np.asarray(p["normal"], dtype=float)
        k = int(np.argmax(np.abs(n)))
        if abs(abs(n[k]) - 1.0) > 1e-9:
            return None
        faces[(k, bool(n[k] > 0))] = (np.asarray(p["center_m"], dtype=float), float(p["area_m2"]))
    if len(plates) != 6 or len(faces) != 6:
        return None
    lo = np.array([faces[(k, False)][0][k] for k in range(3)])
    hi = np.array([faces[(k, True)][0][k] for k in range(3)])
    size, center = hi - lo, 0.5 * (lo + hi)
    if np.any(size <= 0):
        return None
    for (k, _), (c, area) in faces.items():
        if np.linalg.norm(np.delete(c - center, k)) > 1e-6 or abs(area - np.prod(np.delete(size, k))) > 0.05 * area:
            return None
    return {"center_m": center.tolist(), "size_m": size.tolist()}


def _panel(p: Mapping[str, Any], jointed: bool) -> dict[str, Any]:
    n = _unit(p["normal"])
    c = np.asarray(p["center_m"], dtype=float)
    radial = c - np.dot(c, n) * n
    area = float(p["area_m2"])
    if np.linalg.norm(radial) > _MIN_OFFSET_M:
        u, length = _unit(radial), float(np.sqrt(_PANEL_ASPECT * area))
    else:
        least = np.eye(3)[int(np.argmin(np.abs(n)))]
        u, length = _unit(least - np.dot(least, n) * n), float(np.sqrt(area))
    return {"center_m": c.tolist(), "normal": n.tolist(), "u": u.tolist(), "length_m": length,
            "width_m": area / length, "cells": bool(jointed and n[2] > 0.99)}


def _arrays(scenario: Mapping[str, Any], names: list[str]) -> tuple[dict[int, int], dict[int, tuple[int, float]]]:
    """Which truth joint the telemetry's per-array channels move (``crates/sim/src/arrays.rs``).

    Array ``j`` is the ``j``-th appendage of ``[fsw_spacecraft]`` (the truth craft when it is
    ``"truth"``); its drive joint is the truth appendage of the same name (``theta_deg_<j>``),
    its flexible hinges the chain of single sprung or damped children outward, which share
    ``flex_deflection_deg_<j>`` equally. Returns ``{body: array}`` for drives and
    ``{body: (array, share)}`` for hinges.
    """
    raw = scenario["spacecraft"].get("body", [])
    fsw = scenario.get("fsw_spacecraft", "truth")
    fsw_names = names[1:] if fsw == "truth" else [b["name"] for b in fsw.get("body", [])][1:]
    joint = lambda k: raw[k].get("joint") or {}  # noqa: E731
    flexible = lambda k: joint(k).get("stiffness_nm_rad", 0) > 0 or joint(k).get("damping_nm_s_rad", 0) > 0  # noqa: E731
    drives, hinges = {}, {}
    for j, name in enumerate(fsw_names):
        if name not in names[1:]:
            continue
        k = names.index(name)
        drives[k] = j
        chain = []
        while True:
            children = [c for c in range(k + 1, len(names)) if joint(c).get("parent") == names[k]]
            if len(children) != 1 or not flexible(children[0]):
                break
            k = children[0]
            chain.append(k)
        hinges.update({c: (j, 1.0 / len(chain)) for c in chain})
    return drives, hinges


def craft_geometry(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """Bodies (tree, joints and what moves them, boxes, panels), payload axis and star trackers."""
    desc = heliotrope.Spacecraft.from_dict(scenario["spacecraft"]).to_dict()
    raw = scenario["spacecraft"].get("body", [])
    names = [b["name"] for b in desc["body"]]
    drives, hinges = _arrays(scenario, names)
    bodies = []
    for k, b in enumerate(desc["body"]):
        plates = b.get("plate", [])
        box = _box(plates)
        joint = b.get("joint")
        bodies.append({
            "name": b["name"],
            "parent": names.index(joint["parent"]) if joint else -1,
            "axis": joint["axis"] if joint else None,
            "position_m": joint["position_m"] if joint else [0.0, 0.0, 0.0],
            "com_m": joint["child_com_m"] if joint else [0.0, 0.0, 0.0],
            "rest_deg": float((raw[k].get("joint") or {}).get("rest_angle_deg", 0.0)) if joint else 0.0,
            "drive_of": drives.get(k, -1),
            "hinge_of": list(hinges[k]) if k in hinges else None,
            "boxes": [box] if box else [],
            "panels": [] if box else [_panel(p, joint is not None) for p in plates],
        })
    return {"bodies": bodies, "payload_axis_b": payload_axis_b(scenario).tolist(),
            "star_trackers": star_trackers(scenario)}


def star_trackers(scenario: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each ``[hw.star_tracker]`` head (one table or an array of them) with its keep-outs."""
    spec = (scenario.get("hw") or {}).get("star_tracker")
    tables = [] if spec is None else [spec] if isinstance(spec, Mapping) else list(spec)
    heads = []
    for i, t in enumerate(tables):
        default_name = "star_tracker" if isinstance(spec, Mapping) else f"star_tracker[{i}]"
        head = {key: t.get(key, value) for key, value in STAR_TRACKER_DEFAULTS.items()}
        head["boresight_b"] = _unit(head["boresight_b"]).tolist()
        heads.append({"name": str(t.get("name", default_name)), **head})
    return heads
