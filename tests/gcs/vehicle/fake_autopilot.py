"""A tiny PX4-like autopilot with perfect tracking, stepped by hand: the state machine's
counterpart until (and besides) the real firmware_sim fleet. No sockets, no asyncio.

It flies in a world frame around `FAKE_SITE` and, like PX4, reports positions in its own frame
around its EKF origin (`origin_offset_ned_m` from the world origin)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flightmath.geodesy import FrameTransform, GeoPoint, MapProjection
from gcs.mavlink._dialect import mav
from gcs.mavlink.codec import Decoder, Frame

HOME_ALT_M = 488.0
FAKE_SITE = GeoPoint(47.397742, 8.545594, HOME_ALT_M)


@dataclass
class FakeAutopilot:
    sysid: int
    spawn_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    refuse_arm: bool = False
    ignore_commands: frozenset[int] = frozenset()
    auto_disarm_s: float | None = 1.0
    speed_m_s: float = 3.0
    silent: bool = False  # stops sending everything (a vehicle gone)
    heartbeat_lost: bool = False  # its HEARTBEATs lost on the link, the rest arrives
    origin_offset_ned_m: tuple[float, float, float] = (0.6, -0.4, 0.2)
    sends_origin: bool = True  # GPS_GLOBAL_ORIGIN once its stream is configured
    refuse: dict[int, int] = field(default_factory=dict)  # command -> MAV_RESULT
    takeoff_short_m: float = 0.0  # NAV_TAKEOFF's climb stops this far below the altitude asked
    clock_rate: float = 1.0  # its telemetry stamps run at this rate of the simulated time (PX4 SITL, loaded)
    takeoff_to_loiter: bool = False  # at the end of its climb AUTO_TAKEOFF becomes AUTO_LOITER (PX4)
    position_error_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # its estimate's, as it reports
    t_s: float = 0.0
    armed: bool = False
    main_mode: int = 4
    sub_mode: int = 3
    commands: list[tuple[float, int, int, tuple[float, ...]]] = field(default_factory=list)
    setpoints: list[tuple[float, str]] = field(default_factory=list)
    timesync_answers: list[int] = field(default_factory=list)
    received: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._mav = mav.MAVLink(None, srcSystem=self.sysid, srcComponent=1)
        self._decoder = Decoder()
        self.pos = list(self.spawn_ned_m)
        self.vel = [0.0, 0.0, 0.0]
        self.target: list[float] | None = None
        self._last_hb_s = -math.inf
        self._landed_since_s: float | None = None
        self.origin = MapProjection(FAKE_SITE).reproject(self.origin_offset_ned_m)
        self.origin = GeoPoint.from_mavlink(*self.origin.to_mavlink())  # a GPS fix's resolution
        self.to_local = FrameTransform.between(FAKE_SITE, self.origin)
        self.to_world = self.to_local.inverse()
        self._origin_due = False

    # --- the vehicle talking --------------------------------------------------------------
    def _pack(self, msg) -> bytes:
        raw = bytes(msg.pack(self._mav))
        self._mav.seq = (self._mav.seq + 1) % 256
        return raw

    def period(self, dt_s: float) -> list[bytes]:
        """Simulate one period and return what the vehicle sends, TIMESYNC request last."""
        self._move(dt_s)
        self.t_s = round(self.t_s + dt_s, 9)
        if self.silent:
            return []
        out = []
        if self.t_s - self._last_hb_s >= 1.0 and not self.heartbeat_lost:
            self._last_hb_s = self.t_s
            base = 1 | (128 if self.armed else 0)
            custom = self.main_mode << 16 | self.sub_mode << 24
            out.append(self._pack(mav.MAVLink_heartbeat_message(2, 12, base, custom, 4, 3)))
            home = self.to_local.position(self.spawn_ned_m)
            out.append(self._pack(mav.MAVLink_home_position_message(0, 0, 0, *home, [1, 0, 0, 0], 0, 0, 0)))
        if self._origin_due and self.sends_origin:
            self._origin_due = False
            out.append(self._pack(mav.MAVLink_gps_global_origin_message(*self.origin.to_mavlink(), 0)))
        t_ms = round(self.t_s * self.clock_rate * 1000)
        estimate = tuple(p + e for p, e in zip(self.pos, self.position_error_m, strict=True))
        local, vel = self.to_local.position(estimate), self.to_local.vector(tuple(self.vel))
        out.append(self._pack(mav.MAVLink_local_position_ned_message(t_ms, *local, *vel)))
        out.append(self._pack(mav.MAVLink_attitude_quaternion_message(t_ms, 1, 0, 0, 0, 0, 0, 0)))
        out.append(self._pack(mav.MAVLink_extended_sys_state_message(0, self.landed_state)))
        out.append(self._pack(mav.MAVLink_timesync_message(0, round(self.t_s * 1e9))))
        return out

    @property
    def on_ground(self) -> bool:
        return self.pos[2] >= -0.01

    @property
    def landed_state(self) -> int:
        return 1 if self.on_ground and self.target is None else 2

    def _move(self, dt_s: float) -> None:
        if self.target is not None and self.armed:
            delta = [t - p for t, p in zip(self.target, self.pos, strict=True)]
            dist = math.sqrt(sum(d * d for d in delta))
            step = min(dist, self.speed_m_s * dt_s)
            self.vel = [d / dist * self.speed_m_s if dist > 1e-9 and step < dist else 0.0 for d in delta]
            self.pos = [
                p + (d / dist * step if dist > 1e-9 else 0.0) for p, d in zip(self.pos, delta, strict=True)
            ]
            if (self.main_mode, self.sub_mode) == (4, 2) and dist < 1e-9 and self.takeoff_to_loiter:
                self.sub_mode = 3
            if self.sub_mode == 6 and self.main_mode == 4 and self.on_ground:
                self.target = None  # touched down
                self._landed_since_s = self.t_s
        landed_s = None if self._landed_since_s is None else self.t_s - self._landed_since_s
        if landed_s is not None and self.auto_disarm_s is not None and landed_s >= self.auto_disarm_s:
            self.armed = False

    # --- the vehicle listening ------------------------------------------------------------
    def receive(self, data: bytes) -> list[bytes]:
        out = []
        for frame in self._decoder.decode(data):
            self.received.append(frame.msg_type)
            out += self._handle(frame)
        return out

    def _handle(self, frame: Frame) -> list[bytes]:
        msg = frame.msg
        if frame.msg_type == "TIMESYNC" and msg.tc1 != 0:
            self.timesync_answers.append(msg.ts1)
        elif frame.msg_type in ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET"):
            self.setpoints.append((self.t_s, frame.msg_type))
            if frame.msg_type == "SET_POSITION_TARGET_LOCAL_NED" and self.main_mode == 6:
                self.target = list(self.to_world.position((msg.x, msg.y, msg.z)))
        elif frame.msg_type == "COMMAND_LONG":
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            self.commands.append((self.t_s, msg.command, msg.confirmation, params))
            if self.silent or msg.command in self.ignore_commands:
                return []
            result = self._command(msg.command, params)
            return [self._pack(mav.MAVLink_command_ack_message(msg.command, result))]
        return []

    def _command(self, command: int, p: tuple[float, ...]) -> int:
        if command in self.refuse:
            return self.refuse[command]
        if command in (511, 512):
            self._origin_due |= int(p[0]) == 49  # PX4 sends its origin when the stream starts
            return 0
        if command == 400:
            if p[0] == 1 and self.refuse_arm:
                return 2
            self.armed = p[0] == 1
            return 0
        if command == 22:
            if not self.armed:
                return 2
            self.main_mode, self.sub_mode = 4, 2
            self.target = [self.pos[0], self.pos[1], -(p[6] - HOME_ALT_M) + self.takeoff_short_m]
            return 0
        if command == 176:
            recent = [t for t, _ in self.setpoints if self.t_s - t <= 0.5]
            if int(p[1]) == 6 and not recent:
                return 2
            self.main_mode, self.sub_mode = int(p[1]), int(p[2])
            return 0
        if command == 21:
            self.main_mode, self.sub_mode = 4, 6
            self.target = [self.pos[0], self.pos[1], 0.0]
            return 0
        return 3
