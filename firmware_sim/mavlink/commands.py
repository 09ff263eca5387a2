"""COMMAND_LONG / COMMAND_INT handlers: MAV_CMD id -> function returning a MAV_RESULT.

Unknown commands get UNSUPPORTED; every command gets exactly one COMMAND_ACK (sent by the caller).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from firmware_sim import geo
from firmware_sim.autopilot.commander import Result
from firmware_sim.autopilot.modes import FlightMode
from firmware_sim.mavlink.link import UdpLink
from firmware_sim.mavlink.telemetry import BUILDERS

if TYPE_CHECKING:
    from firmware_sim.vehicle import SimVehicle

log = logging.getLogger(__name__)
M = mavlink
FORCE_MAGIC = 21196
GLOBAL_RELATIVE_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


@dataclass(frozen=True)
class Command:
    """COMMAND_LONG and COMMAND_INT in one shape; for COMMAND_INT, p5/p6 are degrees."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int = M.MAV_FRAME_GLOBAL  # COMMAND_LONG positions are AMSL

    @classmethod
    def from_message(cls, msg: M.MAVLink_message) -> Command:
        if msg.get_type() == "COMMAND_INT":
            lat = msg.x / 1e7 if msg.x != 0 else math.nan
            lon = msg.y / 1e7 if msg.y != 0 else math.nan
            return cls(
                msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, lat, lon, msg.z), msg.frame
            )
        return cls(
            msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        )


# A handler's result, or its result and the message it answers with (sent after the ACK).
Outcome = Result | tuple[Result, M.MAVLink_message]
Handler = Callable[["SimVehicle", UdpLink, Command], Outcome]


def as_int(value: float, default: int = -1) -> int:
    """A float parameter as an integer; NaN/inf (MAVLink's 'unset') give the default."""
    return round(value) if math.isfinite(value) else default


def _arm_disarm(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    force = as_int(c.params[1]) == FORCE_MAGIC
    if as_int(c.params[0]) == 1:
        return v.commander.arm(v.now_us, force)
    return v.commander.disarm(force)


def _set_mode(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    base, main, sub = (as_int(p, 0) for p in c.params[:3])
    if not base & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return Result.UNSUPPORTED  # PX4 only knows its custom modes
    mode = FlightMode.from_main_sub(main, sub)
    if mode is None:
        return Result.UNSUPPORTED
    return v.commander.set_mode(mode, v.now_us)


def _altitude_above_home_m(v: SimVehicle, c: Command, alt: float) -> float | None:
    if math.isnan(alt):
        return None
    if c.frame in GLOBAL_RELATIVE_FRAMES:
        return alt
    home_down = (v.commander.home_ned_m or (0.0, 0.0, 0.0))[2]
    return alt - (v.site.alt_m - home_down)  # PX4: NAV_TAKEOFF param7 is AMSL


def _takeoff(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    return v.commander.takeoff(_altitude_above_home_m(v, c, c.params[6]))


def _land(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    return v.commander.set_mode(FlightMode.LAND, v.now_us)


def _rtl(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    return v.commander.set_mode(FlightMode.RTL, v.now_us)


def _reposition(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    here = v.view().pos_ned_m
    lat, lon, alt = c.params[4], c.params[5], c.params[6]
    north, east, _ = here if math.isnan(lat) else geo.global_to_ned(v.site, lat, lon, 0.0)
    above_home = _altitude_above_home_m(v, c, alt)
    home_down = (v.commander.home_ned_m or (0.0, 0.0, 0.0))[2]
    down = here[2] if above_home is None else home_down - above_home
    return v.commander.reposition((north, east, down))


def _set_home(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    if as_int(c.params[0]) == 1:
        v.commander.set_home(v.view().pos_ned_m)
    else:
        v.commander.set_home(tuple(geo.global_to_ned(v.site, *c.params[4:7])))  # type: ignore[arg-type]
    return Result.ACCEPTED


def _terminate(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    return v.commander.terminate() if c.params[0] > 0.5 else Result.ACCEPTED


def _set_message_interval(v: SimVehicle, link: UdpLink, c: Command) -> Result:
    """PX4 answers FAILED for a message it cannot stream, and for HEARTBEAT at any rate."""
    msg_id = as_int(c.params[0])
    if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
        return Result.FAILED
    known = v.streams_of(link).set_interval(msg_id, as_int(c.params[1], 0), v.now_us)
    return Result.ACCEPTED if known else Result.FAILED


def _get_message_interval(v: SimVehicle, link: UdpLink, c: Command) -> Outcome:
    msg_id = as_int(c.params[0])
    if msg_id not in BUILDERS:
        return Result.UNSUPPORTED
    interval = v.streams_of(link).interval_of(msg_id)
    return Result.ACCEPTED, M.MAVLink_message_interval_message(msg_id, interval)


def _request_message(v: SimVehicle, link: UdpLink, c: Command) -> Outcome:
    return _reply_with(v, as_int(c.params[0]))


def _reply_with(v: SimVehicle, msg_id: int) -> Outcome:
    if msg_id not in BUILDERS:
        return Result.UNSUPPORTED
    return Result.ACCEPTED, BUILDERS[msg_id](v.snapshot())


# Commands that change the flight mode: accepted, the new mode is announced at once.
MODE_COMMANDS = frozenset(
    (M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
)

HANDLERS: dict[int, Handler] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    M.MAV_CMD_DO_SET_MODE: _set_mode,
    M.MAV_CMD_NAV_TAKEOFF: _takeoff,
    M.MAV_CMD_NAV_LAND: _land,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: _rtl,
    M.MAV_CMD_DO_REPOSITION: _reposition,
    M.MAV_CMD_DO_SET_HOME: _set_home,
    M.MAV_CMD_DO_FLIGHTTERMINATION: _terminate,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
    M.MAV_CMD_REQUEST_MESSAGE: _request_message,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda v, link, c: _reply_with(
        v, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
    ),
    M.MAV_CMD_GET_HOME_POSITION: lambda v, link, c: _reply_with(v, M.MAVLINK_MSG_ID_HOME_POSITION),
}


def execute(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    """Run one command and acknowledge it to its sender."""
    cmd = Command.from_message(msg)
    handler = HANDLERS.get(cmd.command)
    reply = None
    try:
        outcome = Result.UNSUPPORTED if handler is None else handler(v, link, cmd)
        result, reply = outcome if isinstance(outcome, tuple) else (outcome, None)
    except Exception:  # a command must never go unanswered, whatever its parameters
        log.exception("vehicle %d: command %d failed", v.sysid, cmd.command)
        link.counters.handler_errors += 1
        result = Result.FAILED
    v.send(
        link,
        M.MAVLink_command_ack_message(
            command=cmd.command,
            result=int(result),
            progress=0,
            result_param2=0,
            target_system=msg.get_srcSystem(),
            target_component=msg.get_srcComponent(),
        ),
    )
    if reply is not None:
        v.send(link, reply)
    if cmd.command in MODE_COMMANDS and result == Result.ACCEPTED:
        v.heartbeat_now()
