"""How an agent's files are named: `l0.mcap` for one aircraft, `l0+f1.mcap` for a group.

`gcs agent` names its recording and summary by what it flies; the supervisor starts agents by
that name and finds each aircraft's part by it (`gcs supervise --agents-dir`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

SEPARATOR = "+"  # a group's aircraft may not have it in their names (gcs.flight.agent_runner)


def group_name(aircraft: Sequence[str]) -> str:
    """`l0`, or a group's `l0+f1`."""
    return SEPARATOR.join(aircraft)


def part_file(agents_dir: Path, name: str, suffix: str) -> Path:
    """Aircraft `name`'s file in `agents_dir`: its own agent's, else the group agent's whose name
    includes it; its own agent's path if neither is there."""
    own = agents_dir / f"{name}{suffix}"
    if own.exists():
        return own
    for path in sorted(agents_dir.glob(f"*{SEPARATOR}*{suffix}")):
        if name in path.name[: -len(suffix)].split(SEPARATOR):
            return path
    return own
