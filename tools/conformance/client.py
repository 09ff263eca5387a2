"""One scripted pymavlink client, run unchanged against the mock and against PX4 SIH.

It talks to one autopilot as a third-party ground station would (pymavlink, its own ports) and
writes down everything: every message received with its arrival time, every command's result,
every setpoint it sent. The sequence: connect, wait armable, arm, take off 5 m, offboard with an
altitude hold, roll steps, a roll sine, a thrust step, position and velocity setpoints, setpoint
loss, then the autopilot's own failsafe to its end (or, in quick mode, a commanded landing),
disarm, try to arm again.
Measurements are made afterwards from the trace (`measures.py`), never during the flight.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from flightmath import quaternion

PREARM = 0x10000000  # MAV_SYS_STATUS_PREARM_CHECK
TAKEOFF_HEIGHT_M = 5.0
SETPOINT_PERIOD_S = 0.02
RATE_WINDOW_S = 5.0
ROLL_STEPS_DEG = (10.0, 0.0, -10.0, 0.0)  # 1.5 s each
Vec3 = tuple[float, float, float]
# The setpoints the transit guard sends (gcs/flight/transit_stage.py): a position 3 m north, then,
# flying there, a velocity across it, then a stop, then the position it started from.
GOTO_NORTH_M = 3.0
GOTO_S = 1.8
ACROSS_E_M_S = 1.0
ACROSS_S = 2.0
STOP_S = 1.5
_MAV = mavutil.mavlink
# SET_POSITION_TARGET_LOCAL_NED's type_mask: position, velocity and yaw used, or velocity and yaw
POS_VEL_YAW = (
    _MAV.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | _MAV.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | _MAV.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | _MAV.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)
VEL_YAW = (
    POS_VEL_YAW
    | _MAV.POSITION_TARGET_TYPEMASK_X_IGNORE
    | _MAV.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | _MAV.POSITION_TARGET_TYPEMASK_Z_IGNORE
)


@dataclass
class Trace:
    """What the client saw and did, on one monotonic clock (seconds from the client's start)."""

    messages: list[tuple[float, str, Any]] = field(default_factory=list)
    commands: list[tuple[float, str, int | None]] = field(default_factory=list)  # (t, what, result)
    setpoints: list[tuple[float, float, float, float]] = field(default_factory=list)  # t, roll, pitch, thrust
    targets: list[tuple[float, Any, Any]] = field(default_factory=list)  # t, position or None, velocity
    marks: dict[str, float] = field(default_factory=dict)  # named instants of the script
    notes: dict[str, Any] = field(default_factory=dict)

    def of(self, msg_type: str, since: float = -math.inf, until: float = math.inf) -> list[tuple[float, Any]]:
        return [(t, m) for t, ty, m in self.messages if ty == msg_type and since <= t <= until]


class ScriptError(RuntimeError):
    pass


class Client:
    def __init__(self, url: str, sysid: int, hover_guess: float, quick: bool) -> None:
        self.m = mavutil.mavlink_connection(url, source_system=255, source_component=190)
        self.sysid, self.hover, self.quick = sysid, hover_guess, quick
        self.t0 = time.monotonic()
        self.trace = Trace()
        self.state: dict[str, Any] = {}
        self._last_hb_sent = -math.inf

    # --- plumbing -------------------------------------------------------------------------
    def now(self) -> float:
        return time.monotonic() - self.t0

    def pump(self, timeout_s: float = 0.002) -> None:
        """Receive what is there (up to one message's wait) and keep our 1 Hz heartbeat."""
        if self.now() - self._last_hb_sent >= 1.0:
            self._last_hb_sent = self.now()
            self.m.mav.heartbeat_send(6, 8, 0, 0, 0)  # GCS, invalid autopilot
        msg = self.m.recv_match(blocking=True, timeout=timeout_s)
        while msg is not None:
            ty = msg.get_type()
            if msg.get_srcSystem() == self.sysid and ty != "BAD_DATA":
                self.trace.messages.append((self.now(), ty, msg))
                self.state[ty] = msg
            msg = self.m.recv_match(blocking=False)

    def wait(
        self, cond: Callable[[], bool], timeout_s: float, what: str, tick: Callable[[], None] | None = None
    ) -> float:
        end = self.now() + timeout_s
        while self.now() < end:
            if tick:
                tick()
            self.pump()
            if cond():
                return self.now()
        raise ScriptError(f"no {what} within {timeout_s:g} s ({self._last_heard()})")

    def command(self, what: str, command: int, *params: float, timeout_s: float = 3.0) -> int | None:
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        sent = self.now()
        self.m.mav.command_long_send(self.sysid, 1, command, 0, *p)
        result: int | None = None
        end = sent + timeout_s
        while self.now() < end and result is None:
            self.pump()
            ack = self.state.get("COMMAND_ACK")
            if ack is not None and ack.command == command and self._ack_after(sent):
                result = ack.result
            self._tick()
        self.trace.commands.append((sent, what, result))
        return result

    def _ack_after(self, t: float) -> bool:
        return any(ty == "COMMAND_ACK" and at >= t for at, ty, _ in self.trace.messages[-50:])

    def mode(self) -> tuple[int, int]:
        hb = self.state.get("HEARTBEAT")
        return (0, 0) if hb is None else ((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF)

    # --- offboard streaming ---------------------------------------------------------------
    _stream: Callable[[float], tuple[float, float, float | None]] | None = None
    _next_sp = 0.0

    _target: tuple[Vec3 | None, Vec3] | None = None  # streamed instead of attitude while set

    def _tick(self) -> None:
        if self._target is not None and self.now() >= self._next_sp:
            self._next_sp = max(self._next_sp + SETPOINT_PERIOD_S, self.now())
            pos, vel = self._target
            mask = VEL_YAW if pos is None else POS_VEL_YAW
            x, y, z = pos if pos is not None else (0.0, 0.0, 0.0)
            self.m.mav.set_position_target_local_ned_send(0, self.sysid, 1, 1, mask, x, y, z, *vel,
                                                          0, 0, 0, 0.0, 0.0)  # fmt: skip
            self.trace.targets.append((self.now(), pos, vel))
            return
        if self._stream is None or self.now() < self._next_sp:
            return
        self._next_sp = max(self._next_sp + SETPOINT_PERIOD_S, self.now())
        roll, pitch, thrust = self._stream(self.now())
        if thrust is None:
            thrust = self._altitude_hold(roll, pitch)
        q = quaternion.from_euler(math.radians(roll), math.radians(pitch), 0.0)
        self.m.mav.set_attitude_target_send(0, self.sysid, 1, 7, [float(c) for c in q], 0.0, 0.0, 0.0, thrust)
        self.trace.setpoints.append((self.now(), roll, pitch, thrust))

    def _altitude_hold(self, roll: float, pitch: float) -> float:
        """A slow PI on height (the client's own, the same against both autopilots): its
        integrator settles on the hover thrust; tilt is compensated."""
        lp = self.state.get("LOCAL_POSITION_NED")
        if lp is None:
            return self.hover
        err = lp.z - self.state["hold_z"]  # positive: too low (NED)
        self.hover += 0.025 * err * SETPOINT_PERIOD_S
        thrust = self.hover + 0.08 * err + 0.06 * lp.vz
        tilt = math.cos(math.radians(roll)) * math.cos(math.radians(pitch))
        return min(0.95, max(0.05, thrust / max(tilt, 0.5)))

    def stream_for(self, seconds: float, shape: Callable[[float], tuple[float, float, float | None]]) -> None:
        start = self.now()
        self._stream = lambda t: shape(t - start)
        end = start + seconds
        while self.now() < end:
            self._tick()
            self.pump(0.001)

    def targets_for(self, seconds: float, pos: Vec3 | None, vel: Vec3) -> None:
        """Stream SET_POSITION_TARGET_LOCAL_NED (position and velocity, or velocity alone)."""
        self._stream = None
        self._target = (pos, vel)
        end = self.now() + seconds
        while self.now() < end:
            self._tick()
            self.pump(0.001)

    def stop_stream(self) -> float:
        self._stream = self._target = None
        return max(sent[0] for sent in (*self.trace.setpoints[-1:], *self.trace.targets[-1:]))

    def position_and_velocity_setpoints(self) -> None:
        """Hold a point, fly to one 3 m north, switch to a velocity across while flying there,
        stop, fly back: PX4's answers to the setpoints the transit guard sends."""
        tr, lp = self.trace, self.state["LOCAL_POSITION_NED"]
        here = (lp.x, lp.y, self.state["hold_z"])
        still = (0.0, 0.0, 0.0)
        self.targets_for(3.0, here, still)
        tr.marks["goto"] = self.now()
        self.targets_for(GOTO_S, (here[0] + GOTO_NORTH_M, here[1], here[2]), still)
        tr.marks["across"] = self.now()
        self.targets_for(ACROSS_S, None, (0.0, ACROSS_E_M_S, 0.0))
        tr.marks["stop"] = self.now()
        self.targets_for(STOP_S, None, still)
        tr.marks["back"] = self.now()
        self.targets_for(4.0, here, still)

    # --- the script -----------------------------------------------------------------------
    def run(self) -> Trace:
        self.t0 = time.monotonic()  # the trace's clock starts with the script, not with the socket
        tr = self.trace
        tr.marks["first_heartbeat"] = self.wait(lambda: "HEARTBEAT" in self.state, 30, "HEARTBEAT")
        tr.notes["heartbeat_10hz"] = self.command("SET_MESSAGE_INTERVAL HEARTBEAT 10 Hz", 511, 0, 100_000)
        self.command("REQUEST_MESSAGE AUTOPILOT_VERSION", 512, 148)
        for _ in range(5):
            self.command("REQUEST_MESSAGE GPS_GLOBAL_ORIGIN", 512, 49)
            if "GPS_GLOBAL_ORIGIN" in self.state:
                break
        self.wait(lambda: "AUTOPILOT_VERSION" in self.state, 3, "AUTOPILOT_VERSION")
        tr.marks["prearm_ok"] = self.wait(self._armable, 30, "pre-arm OK")
        tr.marks["rates"] = self.now()  # default streams, booted and idle
        self.wait(lambda: self.now() >= tr.marks["rates"] + RATE_WINDOW_S, RATE_WINDOW_S + 1, "rate window")
        self.wait(lambda: "HOME_POSITION" in self.state, 5, "HOME_POSITION")
        home = self.state["HOME_POSITION"]
        tr.notes["home"] = home
        tr.notes["arm"] = self.command("arm", 400, 1)
        tr.marks["takeoff"] = self.now()
        tr.notes["takeoff"] = self.command("NAV_TAKEOFF", 22, 0, 0, 0, math.nan, math.nan, math.nan,
                                           home.altitude / 1000 + TAKEOFF_HEIGHT_M)  # fmt: skip
        self.wait(lambda: self.mode() == (4, 2), 3, "AUTO_TAKEOFF")
        tr.marks["loiter"] = self.wait(lambda: self.mode() == (4, 3), 40, "AUTO_LOITER after take-off")
        self.wait(lambda: self.now() > tr.marks["loiter"] + 3.0, 4, "settling")
        self.state["hold_z"] = self.state["LOCAL_POSITION_NED"].z
        self.stream_for(1.0, lambda t: (0.0, 0.0, None))
        tr.marks["offboard_cmd"] = self.now()
        tr.notes["offboard"] = self.command("DO_SET_MODE OFFBOARD", 176, 1, 6)
        tr.marks["offboard_shown"] = self.wait(lambda: self.mode() == (6, 0), 3, "OFFBOARD in HEARTBEAT",
                                               tick=self._tick)  # fmt: skip
        self.stream_for(5.0, lambda t: (0.0, 0.0, None))
        tr.marks["hover_window"] = self.now() - 2.0
        tr.marks["roll_steps"] = self.now()
        self.stream_for(6.0, lambda t: (ROLL_STEPS_DEG[int(t // 1.5) % 4], 0.0, None))
        tr.marks["roll_sine"] = self.now()
        self.stream_for(6.0, lambda t: (5.0 * math.sin(2 * math.pi * 0.5 * t), 0.0, None))
        tr.marks["sine_end"] = self.now()
        self.stream_for(2.0, lambda t: (0.0, 0.0, None))
        tr.notes["hover_thrust"] = self.hover
        tr.marks["thrust_step"] = self.now()
        self.stream_for(0.6, lambda t: (0.0, 0.0, self.hover + 0.1))
        tr.marks["thrust_step_end"] = self.now()
        self.stream_for(3.0, lambda t: (0.0, 0.0, None))
        self.position_and_velocity_setpoints()
        tr.marks["last_setpoint"] = self.stop_stream()
        tr.marks["failsafe_mode"] = self.wait(lambda: self.mode() != (6, 0), 5, "a failsafe mode change")
        if self.quick:
            tr.notes["land"] = self.command("NAV_LAND", 21)
        tr.marks["disarmed"] = self.wait(lambda: not self._armed(), 90, "disarm after landing")
        self.wait(lambda: self.now() > tr.marks["disarmed"] + 1.5, 3, "the mode after disarm")
        tr.notes["mode_after"] = self.mode()
        tr.notes["rearm"] = self.command("arm again", 400, 1)
        if tr.notes["rearm"] == 0:
            self.command("disarm", 400, 0)
        return tr

    def _last_heard(self) -> str:
        heard = [t for t, ty, _ in self.trace.messages[-200:] if ty == "HEARTBEAT"]
        age = f"{self.now() - heard[-1]:.2f} s ago" if heard else "never"
        return f"last HEARTBEAT {age}, mode {self.mode()}, armed {self._armed()}"

    def _armable(self) -> bool:
        s = self.state.get("SYS_STATUS")
        return s is not None and bool(s.onboard_control_sensors_health & PREARM)

    def _armed(self) -> bool:
        hb = self.state.get("HEARTBEAT")
        return hb is not None and bool(hb.base_mode & 128)
