"""What every benchmark returns, and the machine it ran on."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Figure:
    """One measured figure, with the 1-minute load average when it was taken."""

    benchmark: str  # e.g. "1 full loop"
    name: str  # what was measured
    value: float | None  # None: could not be measured (see detail)
    unit: str  # "×", "Hz", "ms", "msg/s", ...
    target: str = ""  # e.g. "≥ 20" (in `unit`), empty when the issue sets none
    met: bool | None = None
    load_1m: float = field(default_factory=lambda: os.getloadavg()[0])
    detail: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def at_least(value: float | None, target: float) -> bool | None:
    return None if value is None else value >= target


def at_most(value: float | None, target: float) -> bool | None:
    return None if value is None else value <= target


def best_rate(fn: Callable[[], object], calls: int, repeats: int = 5) -> float:
    """Calls per second of `fn`, from the fastest of `repeats` runs of `calls` calls."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, time.perf_counter() - start)
    return calls / best


def yardstick_s() -> float:
    """The best of three `sum(range(10**7))`: one core's pure-Python speed, to tell a slower
    machine from a slower commit (0.29 s on the AMD EPYC of 2026-12-17)."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        sum(range(10**7))
        best = min(best, time.perf_counter() - start)
    return round(best, 3)


def cpu_ticks() -> list[int]:
    """/proc/stat's first line: user, nice, system, idle, iowait, irq, softirq, steal (jiffies)."""
    try:
        return [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:9]]
    except (OSError, ValueError, IndexError):
        return []


def steal_share(before: list[int], after: list[int]) -> float | None:
    """The share of CPU time the hypervisor took between two `cpu_ticks()` (a shared VM)."""
    if len(before) != 8 or len(after) != 8:
        return None
    delta = [b - a for a, b in zip(before, after, strict=True)]
    return round(delta[7] / sum(delta), 3) if sum(delta) else None


def machine() -> dict[str, Any]:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = bool(
            subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.strip()
        )  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = "unknown", False
    return {
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "commit": commit + ("+dirty" if dirty else ""),
        "nproc": os.cpu_count(),
        "cpu_model": model,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "load_1m_5m_15m": [round(x, 2) for x in os.getloadavg()],
        "yardstick_s": yardstick_s(),
    }


def generated_mission(clusters: int, followers: int, folder: Path) -> Path:
    """`gcs generate-mission` written to folder; 1 + M + M·F aircraft."""
    from gcs.mission.generate import generate_mission_toml

    path = folder / f"gen-{clusters}x{followers}.toml"
    path.write_text(generate_mission_toml(clusters, followers), encoding="utf-8")
    return path
