"""A blocking pymavlink (mavutil) ground-station client for one vehicle, with waits on its
messages. Deadlines are wall-clock seconds; every wait is bounded."""

from __future__ import annotations

import os
import queue
import struct
import threading
import time
from collections.abc import Callable

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

GCS_SYSID, GCS_COMPID = 245, 190
NAN = float("nan")


class Client:
    def __init__(self, port: int, sysid: int):
        self.sysid = sysid
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=GCS_SYSID, source_component=GCS_COMPID,
            dialect="common",
        )
        self.mav: mavlink.MAVLink = self.conn.mav
        # A reader thread keeps the socket empty: a full receive buffer would drop replies.
        self._inbox: queue.Queue = queue.Queue()
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while not self._closed.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is not None and msg.get_type() != "BAD_DATA":
                self._inbox.put(msg)

    def close(self) -> None:
        self._closed.set()
        self._reader.join(2)
        self.conn.close()

    def wait(self, msg_type: str | list[str], cond: Callable[[object], bool] = lambda m: True,
             timeout_s: float = 10.0):
        types = {msg_type} if isinstance(msg_type, str) else set(msg_type)
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            assert left > 0, f"no {msg_type} within {timeout_s} s"
            try:
                msg = self._inbox.get(timeout=left)
            except queue.Empty:
                continue
            if msg.get_type() in types and msg.get_srcSystem() == self.sysid and cond(msg):
                return msg

    def drain(self) -> None:
        """Forget everything received so far."""
        while True:
            try:
                self._inbox.get_nowait()
            except queue.Empty:
                return

    def await_peer(self) -> None:
        """mavutil's udpin only knows where to send after it has received something."""
        if not self.conn.clients:  # udpin sends to every address it has heard from
            self.heartbeat()

    def command(self, command: int, *params: float, timeout_s: float = 5.0,
                target: int | None = None) -> int:
        """COMMAND_LONG with up to 7 params; returns the COMMAND_ACK result."""
        self.await_peer()
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(
            target_system=self.sysid if target is None else target, target_component=1,
            command=command, confirmation=0, param1=p[0], param2=p[1], param3=p[2],
            param4=p[3], param5=p[4], param6=p[5], param7=p[6],
        )
        ack = self.wait("COMMAND_ACK", lambda m: m.command == command, timeout_s)
        return ack.result

    def heartbeat(self, cond: Callable[[object], bool] = lambda m: True, timeout_s: float = 10.0):
        return self.wait("HEARTBEAT", cond, timeout_s)

    def wait_mode(self, custom_mode: int, timeout_s: float = 10.0):
        return self.heartbeat(lambda m: m.custom_mode == custom_mode, timeout_s)

    def wait_armed(self, armed: bool, timeout_s: float = 10.0):
        flag = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return self.heartbeat(lambda m: bool(m.base_mode & flag) == armed, timeout_s)

    def set_mode(self, main: int, sub: int = 0) -> int:
        return self.command(mavlink.MAV_CMD_DO_SET_MODE,
                            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def send_position_target(self, north: float, east: float, down: float) -> None:
        self.mav.set_position_target_local_ned_send(
            time_boot_ms=0, target_system=self.sysid, target_component=1,
            coordinate_frame=mavlink.MAV_FRAME_LOCAL_NED, type_mask=0b0000_1111_1111_1000,
            x=north, y=east, z=down, vx=0, vy=0, vz=0, afx=0, afy=0, afz=0, yaw=0, yaw_rate=0,
        )

    def send_attitude_target(self, q: tuple[float, ...], thrust: float, type_mask: int = 7) -> None:
        self.mav.set_attitude_target_send(
            time_boot_ms=0, target_system=self.sysid, target_component=1, type_mask=type_mask,
            q=list(q), body_roll_rate=0, body_pitch_rate=0, body_yaw_rate=0, thrust=thrust,
        )

    def set_param(self, name: str, value: float):
        """PARAM_SET of a REAL32 parameter; returns the PARAM_VALUE echo."""
        self.await_peer()
        self.mav.param_set_send(self.sysid, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name)

    def set_param_int(self, name: str, value: int):
        """PARAM_SET of an INT32 parameter, encoded byte-wise as PX4 expects."""
        self.await_peer()
        self.mav.param_set_send(self.sysid, 1, name.encode(), int_as_float(value),
                                mavlink.MAV_PARAM_TYPE_INT32)
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name
                         and float_as_int(m.param_value) == value)


def int_as_float(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


def float_as_int(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]
