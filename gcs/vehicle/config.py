"""The per-vehicle state machine's phases and tunables (all times in Clock seconds)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from gcs.mavlink import ids
from gcs.vehicle.commands import CommandPolicy
from gcs.vehicle.telemetry import Vec3


class Phase(enum.Enum):
    DISCOVER = "discover"  # waiting for the autopilot's first HEARTBEAT
    CONFIGURE = "configure"  # SET_MESSAGE_INTERVAL, then EKF origin, position and attitude
    ARM = "arm"  # pre-arm checks passed, then armed
    TAKEOFF = "takeoff"  # NAV_TAKEOFF to the start point's height
    GOTO_START = "goto_start"  # pre-stream position setpoints, OFFBOARD, fly to start
    READY = "ready"  # holding the start point in OFFBOARD
    MISSION = "mission"  # the orchestrator's attitude + thrust each tick
    CLEARING = "clearing"  # sideways, at its height, to a landing spot clear of the others
    LANDING = "landing"  # NAV_LAND, then landed and disarmed
    DONE = "done"
    LOST = "lost"  # no heartbeat: left to its own failsafe
    FAILED = "failed"  # `Vehicle.error` holds the typed error
    UNSEEN = "unseen"  # never heard from: nothing flown, so not DONE

    @property
    def terminal(self) -> bool:
        return self in (Phase.DONE, Phase.LOST, Phase.FAILED, Phase.UNSEEN)


# landed by the flight's decision (battery, fence, operator), not failed: not ready again
LANDING_OR_DOWN = (Phase.CLEARING, Phase.LANDING, Phase.DONE)


@dataclass(frozen=True)
class VehicleConfig:
    name: str
    start_ned_m: Vec3  # in the mission's common NED frame (`gcs.vehicle.frames`)
    sysid: int | None = None  # None: adopt the first autopilot heard on this link
    start_yaw_ned_rad: float = 0.0
    control_rate_hz: float = 50.0  # LOCAL_POSITION_NED and ATTITUDE_QUATERNION rate
    velocity_bias_tau_s: float = 0.0  # > 0: velocity follows the positions (gcs.vehicle.velocity)
    extra_streams_hz: dict[int, float] = field(default_factory=lambda: {ids.MSG_ID_EXTENDED_SYS_STATE: 5.0})
    lockstep: bool = False  # True: defer TIMESYNC answers to the period driver
    command: CommandPolicy = field(default_factory=CommandPolicy)
    lost_after_s: float = 3.0  # no frame of any kind this long after discovery: LOST
    discover_timeout_s: float | None = 30.0  # never heard from this long: UNSEEN (None: wait)
    gcs_heartbeat_period_s: float = 1.0
    # our TIMESYNC requests (the vehicle's clock and the latency): 10 Hz, as PX4 asks us, so the
    # clock sync follows a rate that wanders within seconds (gcs.vehicle.clock_sync)
    timesync_period_s: float = 0.1
    configure_timeout_s: float = 20.0  # for the EKF origin, first position and attitude
    prearm_timeout_s: float = 30.0  # PX4 passes pre-arm 4-6 s after boot
    takeoff_tolerance_m: float = 0.8  # close enough to go on (PX4 SIH stops 0.35-0.5 m short)
    takeoff_timeout_s: float = 30.0
    prestream_s: float = 0.5  # PX4 wants a setpoint stream before it accepts OFFBOARD
    start_tolerance_m: float = 0.3
    start_speed_m_s: float = 0.3
    goto_start_timeout_s: float = 60.0
    disarm_grace_s: float = 3.0  # landed but still armed this long: disarm ourselves
    landing_timeout_s: float = 60.0
    clearing_tolerance_m: float = 0.1  # this close to the landing spot (horizontally) ...
    clearing_speed_m_s: float = 0.15  # ... and this slow: land (PX4's AUTO_LAND wanders less from rest)
    # near it (start_tolerance_m, start_speed_m_s) this long after it first came near, and not
    # yet this still: land (an estimate that wanders, as GPS's, may never be)
    clearing_settle_s: float = 3.0
    clearing_timeout_s: float = 20.0  # not there by then: land where it is
    landed_height_m: float = 0.15  # above home: landed, when the autopilot reports no landed state
