"""A strict view of one TOML table: typed getters, and unknown keys are errors.

Every error names the file, the dotted key and what was expected, so a user can fix a mission
file without reading our code.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any


class MissionConfigError(ValueError):
    """A mission file that cannot be used; the message says where and why."""


_MISSING = object()


class Table:
    def __init__(self, data: dict[str, Any], path: str, file: Path) -> None:
        self._data = data
        self._path = path
        self._file = file
        self._seen: set[str] = set()

    def _key(self, key: str) -> str:
        return f"{self._path}.{key}" if self._path else key

    def error(self, key: str, expected: str, got: object = _MISSING) -> MissionConfigError:
        tail = "" if got is _MISSING else f", got {got!r}"
        return MissionConfigError(f"{self._file}: key '{self._key(key)}': expected {expected}{tail}")

    def _get(self, key: str, default: object) -> object:
        self._seen.add(key)
        if key in self._data:
            return self._data[key]
        if default is _MISSING:
            raise self.error(key, "a value (the key is missing)")
        return default

    def has(self, key: str) -> bool:
        return key in self._data

    def number(self, key: str, default: object = _MISSING, *, positive: bool = False) -> float:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.error(key, "a finite number", value)
        if positive and value <= 0:
            raise self.error(key, "a number > 0", value)
        return float(value)

    def integer(self, key: str, default: object = _MISSING) -> int:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, "a whole number", value)
        return value

    def string(self, key: str, default: object = _MISSING, choices: tuple[str, ...] = ()) -> str:
        value = self._get(key, default)
        if not isinstance(value, str) or (choices and value not in choices):
            want = f"one of {', '.join(choices)}" if choices else "a string"
            raise self.error(key, want, value)
        return value

    def path_or_none(self, key: str) -> Path | None:
        """A file named relative to the mission file's folder (absolute or ~ as given); None if absent."""
        if not self.has(key):
            self._seen.add(key)
            return None
        return self._file.parent / Path(self.string(key)).expanduser()

    def boolean(self, key: str, default: object = _MISSING) -> bool:
        value = self._get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, "true or false", value)
        return value

    def vec3(self, key: str, default: object = _MISSING) -> tuple[float, float, float]:
        value = self._get(key, default)
        ok = isinstance(value, list | tuple) and len(value) == 3
        if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            raise self.error(key, "a list of 3 numbers", value)
        return (float(value[0]), float(value[1]), float(value[2]))

    def strings(self, key: str, default: object = _MISSING) -> tuple[str, ...]:
        value = self._get(key, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(key, "a list of strings", value)
        return tuple(value)

    def pairs(self, key: str, default: object = _MISSING) -> tuple[tuple[str, str], ...]:
        value = self._get(key, default)
        ok = isinstance(value, list) and all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) for n in p) for p in value
        )
        if not ok:
            raise self.error(key, 'a list of name pairs such as [["a", "b"]]', value)
        return tuple((p[0], p[1]) for p in value)

    def table(self, key: str, default: object = _MISSING) -> Table:
        value = self._get(key, {} if default is not _MISSING else _MISSING)
        if not isinstance(value, dict):
            raise self.error(key, "a table", value)
        return Table(value, self._key(key), self._file)

    def tables(self, key: str) -> Iterator[Table]:
        value = self._get(key, _MISSING)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(key, "an array of tables ([[...]])", value)
        for index, item in enumerate(value):
            yield Table(item, f"{self._key(key)}[{index}]", self._file)

    def finish(self) -> None:
        """Fail on any key that no getter asked for: a typo must not be silently ignored."""
        unknown = sorted(set(self._data) - self._seen)
        if unknown:
            where = f"[{self._path}]" if self._path else "the top level"
            raise MissionConfigError(f"{self._file}: unknown key(s) in {where}: {', '.join(unknown)}")
