"""Inbound dispatch: message type -> handler, with explicit no-op entries for known-and-ignored.

A message type missing from the table is counted as unhandled; a handler that raises is counted
and logged. Nothing a client sends can stop the fleet.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from firmware_sim.autopilot import setpoints
from firmware_sim.autopilot.params import UnknownParamError, from_wire
from firmware_sim.mavlink import commands
from firmware_sim.mavlink.link import UdpLink
from flightmath.geodesy import GeoPoint

if TYPE_CHECKING:
    from firmware_sim.vehicle import SimVehicle

log = logging.getLogger(__name__)
M = mavlink
Handler = Callable[["SimVehicle", UdpLink, M.MAVLink_message], None]


def _ignore(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    """Known and deliberately ignored (e.g. a GCS heartbeat, an RC override without RC)."""


def _attitude_target(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    try:
        sp = setpoints.attitude_setpoint(
            msg.type_mask,
            tuple(msg.q),
            (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate),
            msg.thrust,
        )
    except setpoints.SetpointRejected as exc:
        v.commander.on_rejected_setpoint(str(exc))
        return
    v.commander.on_setpoint(sp, v.now_us)


def _position_target(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    try:
        sp = setpoints.position_setpoint(
            msg.type_mask,
            msg.coordinate_frame,
            (msg.x, msg.y, msg.z),
            (msg.vx, msg.vy, msg.vz),
            msg.yaw,
            msg.yaw_rate,
        )
    except setpoints.SetpointRejected as exc:
        v.commander.on_rejected_setpoint(str(exc))
        return
    pos, vel = v.frame.setpoint_to_world(sp.pos_ned_m, sp.vel_ned_m_s)  # the autopilot flies the world
    v.commander.on_setpoint(dataclasses.replace(sp, pos_ned_m=pos, vel_ned_m_s=vel), v.now_us)


def _set_gps_global_origin(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    """PX4's EKF takes a new origin: the vehicle stays put, its local position jumps."""
    if msg.target_system in (0, v.sysid):
        v.reset_origin(GeoPoint.from_mavlink(msg.latitude, msg.longitude, msg.altitude))


def _timesync(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    if msg.tc1 == 0:  # a request: answer with our (simulated) clock, as PX4 does
        v.send_fields(link, M.MAVLINK_MSG_ID_TIMESYNC, (v.now_us * 1000, msg.ts1))
    elif link is v.api_link:
        v.on_timesync_response(msg.ts1)


def _param_request_list(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    for index in range(len(v.params)):
        v.send_param(link, v.params.name_at(index))


def _param_request_read(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    try:
        name = v.params.name_at(msg.param_index) if msg.param_index >= 0 else msg.param_id
        v.send_param(link, name)
    except (IndexError, UnknownParamError):
        log.debug("PARAM_REQUEST_READ for unknown %r/%d", msg.param_id, msg.param_index)


def _param_set(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    try:
        spec = v.params.spec(msg.param_id)
    except UnknownParamError:
        log.debug("PARAM_SET for unknown %r ignored, as PX4 does", msg.param_id)
        return
    value = from_wire(msg.param_value, spec.param_type)
    v.params.set(spec.name, value)
    v.send_param(link, spec.name)


def _mission_request_list(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    # No missions: an empty list keeps ground stations from retrying.
    v.send(
        link,
        M.MAVLink_mission_count_message(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type),
    )


def _mission_clear_all(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    v.send(
        link,
        M.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), M.MAV_MISSION_ACCEPTED, msg.mission_type
        ),
    )


TABLE: dict[str, Handler] = {
    "COMMAND_LONG": commands.execute,
    "COMMAND_INT": commands.execute,
    "SET_ATTITUDE_TARGET": _attitude_target,
    "SET_POSITION_TARGET_LOCAL_NED": _position_target,
    "SET_GPS_GLOBAL_ORIGIN": _set_gps_global_origin,
    "TIMESYNC": _timesync,
    "PARAM_REQUEST_LIST": _param_request_list,
    "PARAM_REQUEST_READ": _param_request_read,
    "PARAM_SET": _param_set,
    "MISSION_REQUEST_LIST": _mission_request_list,
    "MISSION_CLEAR_ALL": _mission_clear_all,
    "HEARTBEAT": _ignore,
    "SYSTEM_TIME": _ignore,
    "MANUAL_CONTROL": _ignore,
    "RC_CHANNELS_OVERRIDE": _ignore,
    "REQUEST_DATA_STREAM": _ignore,  # deprecated; PX4 ignores it too
    "FILE_TRANSFER_PROTOCOL": _ignore,  # no FTP: clients fall back after a timeout
    "LOG_REQUEST_LIST": _ignore,
    "COMMAND_ACK": _ignore,
    "PING": _ignore,
}


def dispatch(v: SimVehicle, link: UdpLink, msg: M.MAVLink_message) -> None:
    handler = TABLE.get(msg.get_type())
    if handler is None:
        link.counters.rx_unhandled += 1
        return
    try:
        handler(v, link, msg)
    except Exception:
        link.counters.handler_errors += 1
        log.exception("vehicle %d: handler for %s failed", v.sysid, msg.get_type())
