"""Flight events, found by comparing each vehicle's state with the previous period's.

Watching from outside keeps the state machine free of recording hooks: phase changes (lost and
failed vehicles among them), arming, PX4 mode changes (a failsafe shows as an unasked-for mode)
and the landed state. The runner adds its own decisions (mission start, landing and why).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gcs.mavlink import ids
from gcs.record import schemas
from gcs.record.recorder import JsonMessage

TOPIC = "/events"
_MAIN_MODES = {
    0: "none", 1: "manual", 2: "altctl", 3: "posctl", 4: "auto", 5: "acro", 6: "offboard", 7: "stabilized"
}  # fmt: skip
_AUTO_SUB_MODES = {1: "ready", 2: "takeoff", 3: "loiter", 4: "mission", 5: "rtl", 6: "land", 8: "follow"}
_LANDED = {0: "undefined", 1: "on ground", 2: "in air", 3: "taking off", 4: "landing"}


@dataclass(frozen=True)
class VehicleStatus:
    phase: str
    armed: bool
    mode: str
    landed: str
    error: str | None


# What the events are found from, cheap enough to take on the loop each period:
# (phase, armed, PX4 main mode, PX4 sub mode, landed state).
StatusKey = tuple[str, bool, int, int, int]


def status_key(phase: str, tel: Any) -> StatusKey:
    return phase, tel.armed, tel.px4_main_mode, tel.px4_sub_mode, tel.landed_state


def vehicle_status(key: StatusKey, error: str | None = None) -> VehicleStatus:
    phase, armed, main_mode, sub_mode, landed = key
    main = _MAIN_MODES.get(main_mode, str(main_mode))
    if main_mode == ids.PX4_MAIN_MODE_AUTO:
        main += "." + _AUTO_SUB_MODES.get(sub_mode, str(sub_mode))
    return VehicleStatus(phase, armed, main, _LANDED.get(landed, "?"), error)


def event(t_s: float, kind: str, vehicle: str | None, detail: str = "", **data: Any) -> JsonMessage:
    obj = {"t_s": t_s, "kind": kind, "vehicle": vehicle, "detail": detail, "data": data}
    return TOPIC, "gcs.Event", schemas.EVENT, t_s, obj


def changes(t_s: float, name: str, old: VehicleStatus | None, new: VehicleStatus) -> list[JsonMessage]:
    """The events between two statuses of one vehicle (`old` None: the first one seen)."""
    out = []
    if old is None or old.phase != new.phase:
        out.append(event(t_s, "phase", name, f"{old.phase if old else '-'} -> {new.phase}"))
        if new.phase == "lost":
            out.append(event(t_s, "vehicle_lost", name, new.error or ""))
        elif new.phase == "failed":
            out.append(event(t_s, "vehicle_failed", name, new.error or ""))
        elif new.phase == "unseen":
            out.append(event(t_s, "vehicle_unseen", name, new.error or ""))
    if old is not None and old.armed != new.armed:
        out.append(event(t_s, "armed" if new.armed else "disarmed", name))
    if old is not None and old.mode != new.mode:
        out.append(event(t_s, "mode", name, f"{old.mode} -> {new.mode}"))
        if new.phase == "mission" and new.mode != "offboard":
            out.append(event(t_s, "failsafe", name, f"left offboard for {new.mode} during the mission"))
    if old is not None and old.landed != new.landed:
        out.append(event(t_s, "landed_state", name, new.landed))
    return out
