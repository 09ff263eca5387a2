"""Vehicle-config TOML -> frozen config objects: the only place that reads raw dicts.

Layout (every table optional; see docs/firmware_sim.md):
    seed = 1
    [home]            lat_deg, lon_deg, alt_m
    [defaults]        any VehicleConfig key, applied to every vehicle
    [defaults.impairment] / [defaults.uplink_impairment] / [defaults.params]
    [[vehicles]]      one table per vehicle, in index order, same keys as [defaults]
Errors name the file, the key and what was expected; unknown keys are errors.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from firmware_sim.autopilot.params import ParamStore, UnknownParamError
from firmware_sim.config import HomeConfig, ImpairmentConfig, VehicleConfig, default_spawn_ned_m
from firmware_sim.impairment_config import ImpairmentError


class ConfigError(ValueError):
    pass


Parser = Callable[[Any], Any]


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError("a number")
    return float(value)


def _boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise TypeError("true or false")
    return value


def _vector3(value: Any) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise TypeError("a list of 3 numbers")
    return tuple(_number(v) for v in value)  # type: ignore[return-value]


def _attitude_model(value: Any) -> str:
    if value not in ("px4", "first_order"):
        raise TypeError('"px4" or "first_order"')
    return value


def _windows(value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or not all(isinstance(w, list) and len(w) == 2 for w in value):
        raise TypeError("a list of [start_s, end_s] pairs")
    return tuple((_number(start), _number(end)) for start, end in value)


def _params(value: Any) -> tuple[tuple[str, float], ...]:
    if not isinstance(value, dict):
        raise TypeError("a table of PARAM_NAME = number")
    for name in value:
        try:
            ParamStore.spec(name)
        except UnknownParamError:
            raise TypeError(f"known parameter names, not {name!r}") from None
    return tuple((name, _number(v)) for name, v in value.items())


VEHICLE_KEYS: dict[str, Parser] = {
    "spawn_ned_m": _vector3,
    "spawn_yaw_rad": _number,
    "mass_kg": _number,
    "drag_n_s_m": _number,
    "hover_thrust": _number,
    "attitude_model": _attitude_model,
    "attitude_tau_s": _number,
    "paper_disturbance": _boolean,
    "wind_ned_m_s": _vector3,
    "prearm_ok": _boolean,
    "prearm_delay_s": _number,
    "att_delay_s": _number,
    "motor_tau_s": _number,
    "velocity_error_m_s": _number,
    "tilt_error_deg": _number,
    "origin_offset_ned_m": _vector3,
    "params": _params,
}
IMPAIRMENT_KEYS: dict[str, Parser] = {
    **{f.name: _number for f in dataclasses.fields(ImpairmentConfig)},
    "outages_s": _windows,
}
IMPAIRMENT_TABLES = ("impairment", "uplink_impairment")  # what a vehicle sends, what it receives
HOME_KEYS: dict[str, Parser] = {f.name: _number for f in dataclasses.fields(HomeConfig)}


def _table(path: Path, where: str, raw: Any, keys: dict[str, Parser]) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: {where}: expected a table")
    out = {}
    for key, value in raw.items():
        if key not in keys:
            raise ConfigError(
                f"{path}: {where}.{key}: unknown key (expected one of {', '.join(sorted(keys))})"
            )
        try:
            out[key] = keys[key](value)
        except TypeError as exc:
            raise ConfigError(f"{path}: {where}.{key}: expected {exc}, got {value!r}") from None
    return out


def _vehicle(path: Path, where: str, raw: Any) -> dict[str, Any]:
    raw = dict(raw) if isinstance(raw, dict) else raw
    tables = {t: raw.pop(t) for t in IMPAIRMENT_TABLES if t in raw} if isinstance(raw, dict) else {}
    fields = _table(path, where, raw, VEHICLE_KEYS)
    for name, table in tables.items():
        fields[name] = _table(path, f"{where}.{name}", table, IMPAIRMENT_KEYS)
    return fields


def _merge(
    path: Path, where: str, defaults: dict[str, Any], own: dict[str, Any], index: int
) -> VehicleConfig:
    fields = {"spawn_ned_m": default_spawn_ned_m(index), **defaults, **own}
    for name in IMPAIRMENT_TABLES:
        merged = {**defaults.get(name, {}), **own.get(name, {})}
        try:
            fields[name] = ImpairmentConfig(**merged)
        except ImpairmentError as exc:
            raise ConfigError(f"{path}: {where}.{name}.{exc}") from None
    fields["params"] = tuple({**dict(defaults.get("params", ())), **dict(own.get("params", ()))}.items())
    return VehicleConfig(**fields)


@dataclasses.dataclass(frozen=True)
class VehicleFile:
    vehicles: tuple[VehicleConfig, ...]
    default_vehicle: Callable[[int], VehicleConfig]
    home: HomeConfig
    seed: int | None
    signing_key_file: Path | None = None  # relative paths: from the vehicle file's folder


def load(path: Path) -> VehicleFile:
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
    unknown = set(raw) - {"seed", "home", "defaults", "vehicles", "signing_key_file"}
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {sorted(unknown)}")
    seed = raw.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise ConfigError(f"{path}: seed: expected an integer, got {seed!r}")
    home = HomeConfig(**_table(path, "home", raw.get("home", {}), HOME_KEYS))
    defaults = _vehicle(path, "defaults", raw.get("defaults", {}))
    listed = raw.get("vehicles", [])
    if not isinstance(listed, list):
        raise ConfigError(f"{path}: vehicles: expected an array of tables ([[vehicles]])")
    vehicles = tuple(
        _merge(path, f"vehicles[{i}]", defaults, _vehicle(path, f"vehicles[{i}]", v), i)
        for i, v in enumerate(listed)
    )
    key_file = raw.get("signing_key_file")
    if key_file is not None and not isinstance(key_file, str):
        raise ConfigError(f"{path}: signing_key_file: expected a path (a string), got {key_file!r}")
    key_path = None if key_file is None else path.parent / Path(key_file).expanduser()
    return VehicleFile(vehicles, lambda i: _merge(path, "defaults", defaults, {}, i), home, seed, key_path)
