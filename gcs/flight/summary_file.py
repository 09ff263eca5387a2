"""The summary as a JSON file every parser reads: a figure that could not be measured (NaN, or
an infinity) is written as null, not as the NaN token Python's json writes and JSON forbids."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def finite_or_none(value: Any) -> Any:
    """`value` with every non-finite float inside it (dicts, lists, tuples) made None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(v) for v in value]
    return value


def write_summary(path: Path, summary: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(finite_or_none(summary), indent=2, default=str, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")
