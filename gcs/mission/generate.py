"""Generated missions with the triangle's structure at any size: M clusters of F followers.

Leaders sit on a regular M-gon in the X–Z plane (the triangle for M = 3), on a path graph with
only the first hearing l0; each cluster's followers form a path graph whose first member hears
its leader, in slots stacked along ±y so that no two aircraft share a point. Gains, vehicle,
reference and disturbance are the triangle mission's; its geofence too, widened by how far the
formation reaches out, so that every start point is inside it.

With one cluster the ring is a point: (2.3) puts the formation's centre, that one leader, on l0,
and only the separation guard keeps the two apart (the mission says so in a comment).
"""

from __future__ import annotations

import itertools
import math
import re

from gcs.mission.loader import resolve_mission_path

SLOT_SPACING_M = 1.5
_ONE_LEADER_NOTE = [
    "# One leader: (2.3) puts the formation's centre, mean(offset_m) = l1's offset, on l0, so l1",
    "# tracks l0's own position; only [safety] separation_guard keeps the two apart.",
]


def generate_mission_toml(clusters: int, followers: int, min_spacing_m: float = 1.5) -> str:
    """A mission TOML text; `gcs fly --mission <file>` flies it like any other.

    The ring's radius is 1 m (the triangle's) or larger, so that neighbouring leaders are at
    least `min_spacing_m` apart.
    """
    if clusters < 1 or followers < 0:
        raise ValueError("need at least one cluster and a non-negative number of followers")
    chord = 2 * math.sin(math.pi / clusters) if clusters > 1 else 1.0
    radius_m = max(1.0, min_spacing_m / chord)
    base = resolve_mission_path("triangle").read_text(encoding="utf-8")
    head = base[: base.index("[leaders]")].replace(
        'name = "triangle"', f'name = "gen-{clusters}x{followers}"'
    )
    tail = base[base.index("[followers]") : base.index("[[clusters]]")]
    rest = base[base.index("# d(t) =") :]
    names = [f"l{i + 1}" for i in range(clusters)]
    lines = [
        "[leaders]",
        'law = "finite-time"',
        "k1 = 3.5",
        "k2 = 4.2",
        "alpha1 = 0.8",
        "edges = [" + ", ".join(f'["{a}", "{b}"]' for a, b in itertools.pairwise(names)) + "]",
        "",
        *_ONE_LEADER_NOTE * (clusters == 1),
    ]
    for i, name in enumerate(names):
        angle = math.pi / 2 + 2 * math.pi * i / clusters  # l1 on top, as in the triangle
        offset = [radius_m * math.cos(angle), 0.0, radius_m * math.sin(angle)]
        lines += [
            "[[leaders.agents]]",
            f'name = "{name}"',
            f"offset_m = [{offset[0]!r}, 0.0, {offset[2]!r}]",
            f"initial_position_m = [{1.3 * offset[0]!r}, 0.0, {1.3 * offset[2]!r}]",
            *(["b = 1.0"] if i == 0 else []),
            "",
        ]
    lines.append(tail.rstrip() + "\n")
    for c, leader in enumerate(names):
        side = 1.0 if c % 2 else -1.0  # alternate sides of the formation plane
        fnames = [f"f{c + 1}_{k + 1}" for k in range(followers)]
        lines += [
            "[[clusters]]",
            f'leader = "{leader}"',
            "edges = [" + ", ".join(f'["{a}", "{b}"]' for a, b in itertools.pairwise(fnames)) + "]",
            "followers = [",
            *(
                f'  {{ name = "{f}", {"d = 1.0, " if k == 0 else ""}'
                f"slot_offset_m = [0.0, {side * SLOT_SPACING_M * (k + 1)!r}, 0.0] }},"
                for k, f in enumerate(fnames)
            ),
            "]",
            "",
        ]
    # The triangle's fence leaves its reference room to travel; a generated formation reaches
    # further out (its outermost follower slot, its ring), and its start points must be inside.
    extent_m = max(1.3 * radius_m, SLOT_SPACING_M * followers)
    return head + "\n".join(lines) + "\n" + _fence_widened(rest, extent_m)


def _fence_widened(text: str, extent_m: float) -> str:
    block = re.search(r"^\[geofence\]$.*?^radius_m = ([0-9.]+)", text, flags=re.M | re.S)
    if block is None:
        return text  # the base mission has no fence: nothing to widen
    radius_m = float(block.group(1)) + extent_m
    return text[: block.start(1)] + repr(round(radius_m, 3)) + text[block.end(1) :]
