"""Channels Foxglove's 3D panel shows without configuration: the fleet and its formation.

Frame `world` is ENU (z up) at the fleet's shared home, so the ground is z = 0. Each vehicle is
a child frame (FLU body axes) in `/tf`; `/vehicle/<name>/pose` is its pose; `/formation` draws
the aircraft as spheres, the cluster leaders' triangle and each follower's link to its leader.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from flightmath import quaternion
from flightmath.frames import ned_to_paper
from gcs.record import schemas
from gcs.record.recorder import JsonMessage

if TYPE_CHECKING:  # not at run time: the recorder's writer process imports this module
    from gcs.control.hierarchy import Hierarchy

WORLD = "world"
_ENU_FROM_NED = ned_to_paper(np.eye(3))  # symmetric: rows or columns alike
_FRD_FROM_FLU = np.diag([1.0, -1.0, -1.0])
_ROLE_COLOR = {"l0": (0.9, 0.2, 0.2), "leader": (0.2, 0.4, 0.95), "follower": (0.2, 0.75, 0.3)}
_IDENTITY = {
    "position": {"x": 0.0, "y": 0.0, "z": 0.0},
    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
}


def _time(t_s: float) -> dict[str, int]:
    ns = max(0, round(t_s * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _xyz(v: Any) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _color(rgb: tuple[float, float, float], a: float = 1.0) -> dict[str, float]:
    return {"r": rgb[0], "g": rgb[1], "b": rgb[2], "a": a}


def enu_pose(pos_ned_m: Any, q_wxyz_ned_frd: Any) -> tuple[np.ndarray, np.ndarray]:
    """NED position and body-FRD→NED attitude to ENU position and body-FLU→ENU (w, x, y, z);
    rows of (N, 3) and (N, 4) arrays alike."""
    rot = _ENU_FROM_NED @ quaternion.to_rotation_matrix(q_wxyz_ned_frd) @ _FRD_FROM_FLU
    return ned_to_paper(pos_ned_m), quaternion.from_rotation_matrix(rot)


class FleetScene:
    """Builds the Foxglove messages of one period from the vehicles' telemetry."""

    def __init__(self, l0: str, hierarchy: Hierarchy) -> None:
        self._l0 = l0
        self._leaders = hierarchy.leader_names
        self._follower_leader = {
            f: hierarchy.leader_names[i]
            for f, i in zip(hierarchy.follower_names, hierarchy.leader_of_follower, strict=True)
        }

    def _role(self, name: str) -> str:
        return "l0" if name == self._l0 else "leader" if name in self._leaders else "follower"

    def messages(self, t_s: float, poses: dict[str, tuple[Any, Any]]) -> Iterator[JsonMessage]:
        """`poses`: name → (pos_ned_m, q_wxyz) of every vehicle with telemetry."""
        stamp = _time(t_s)
        enu: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        if poses:  # the whole fleet in one conversion (the writer does this every 5th period)
            names = list(poses)
            pos_enu, q_enu = enu_pose(
                np.array([poses[n][0] for n in names]), np.array([poses[n][1] for n in names])
            )
            enu = {n: (pos_enu[i], q_enu[i]) for i, n in enumerate(names)}
        transforms = []
        for name, (pos, q) in enu.items():
            orientation = {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])}
            transforms.append(
                {"timestamp": stamp, "parent_frame_id": WORLD, "child_frame_id": name,
                 "translation": _xyz(pos), "rotation": orientation}
            )  # fmt: skip
            yield (
                f"/vehicle/{name}/pose", "foxglove.PoseInFrame", schemas.POSE_IN_FRAME, t_s,
                {"timestamp": stamp, "frame_id": WORLD,
                 "pose": {"position": _xyz(pos), "orientation": orientation}},
            )  # fmt: skip
        yield "/tf", "foxglove.FrameTransforms", schemas.FRAME_TRANSFORMS, t_s, {"transforms": transforms}
        yield "/formation", "foxglove.SceneUpdate", schemas.SCENE_UPDATE, t_s, self._scene(stamp, enu)

    def _scene(self, stamp: dict[str, int], enu: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict[str, Any]:
        pos = {n: p for n, (p, _) in enu.items()}
        spheres = [
            {"pose": {**_IDENTITY, "position": _xyz(p)}, "size": _xyz((0.35, 0.35, 0.35)),
             "color": _color(_ROLE_COLOR[self._role(n)])}
            for n, p in pos.items()
        ]  # fmt: skip
        texts = [
            {"pose": {**_IDENTITY, "position": _xyz(p + np.array([0.0, 0.0, 0.4]))}, "billboard": True,
             "font_size": 14.0, "scale_invariant": True, "color": _color((1.0, 1.0, 1.0)), "text": n}
            for n, p in pos.items()
        ]  # fmt: skip
        lines = []
        triangle = [pos[n] for n in self._leaders if n in pos]
        if len(triangle) >= 2:
            lines.append(_line(1, triangle, _ROLE_COLOR["leader"], 0.06))
        pairs = [(lead, f) for f, lead in self._follower_leader.items() if f in pos and lead in pos]
        links = [pos[n] for pair in pairs for n in pair]
        if links:
            lines.append(_line(2, links, _ROLE_COLOR["follower"], 0.02))
        entity = {
            "timestamp": stamp, "frame_id": WORLD, "id": "fleet", "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False, "metadata": [], "arrows": [], "cubes": [], "spheres": spheres,
            "cylinders": [], "lines": lines, "triangles": [], "texts": texts, "models": [],
        }  # fmt: skip
        return {"deletions": [], "entities": [entity]}


def _line(kind: int, points: list[Any], rgb: tuple[float, float, float], thickness: float) -> dict[str, Any]:
    return {
        "type": kind, "pose": _IDENTITY, "thickness": thickness, "scale_invariant": False,
        "points": [_xyz(p) for p in points], "color": _color(rgb), "colors": [], "indices": [],
    }  # fmt: skip
