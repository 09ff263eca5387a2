"""One vehicle's PX4-like commander and navigator: arming, modes, failsafes, auto flight.

Scalar per vehicle and run at the control rate (50 Hz); the fleet turns the returned
ControlRequests into arrays for the vectorised controllers. Times are simulated microseconds.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from enum import IntEnum

from firmware_sim.autopilot import navigator
from firmware_sim.autopilot.battery import LOW_BATTERY_ACTIONS, WARNINGS, BatteryLevel, BatterySimulator
from firmware_sim.autopilot.land_detector import LandDetector
from firmware_sim.autopilot.modes import DISARM_ACTION, OFFBOARD_LOSS_ACTION, FlightMode
from firmware_sim.autopilot.params import ParamStore
from firmware_sim.autopilot.requests import (
    IDLE,
    MOTORS_OFF,
    ControlKind,
    ControlRequest,
    VehicleView,
)
from firmware_sim.autopilot.setpoints import AttitudeSetpoint, PositionSetpoint
from firmware_sim.clock.sim_clock import SimClock

log = logging.getLogger(__name__)

STREAM_MAX_GAP_US = 500_000  # PX4 wants offboard setpoints at >= 2 Hz before switching
FAILSAFE_CYCLE_US = 100_000  # the failsafe state machine's update period (PX4 commander ~10 Hz)
FAILSAFE_LATENCY_US = 40_000  # PX4 SIH: "Failsafe activated" 1.04-1.14 s after the last setpoint
HEADING_NOTE_US = 1_000_000  # PX4 SIH's transient pre-arm failure, about a second after boot


class Result(IntEnum):
    """MAV_RESULT values."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class LandedState(IntEnum):
    """MAV_LANDED_STATE values."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


Notify = Callable[[int, str], None]  # (MAV_SEVERITY, text) -> STATUSTEXT


class Commander:
    """`mode` is what HEARTBEAT shows; `user_mode` is the mode last asked for (PX4's "intended
    mode"), which a failsafe overrides while it lasts and which returns once it is over."""

    def __init__(
        self, params: ParamStore, prearm_ok: bool, notify: Notify, clock: SimClock,
        prearm_delay_s: float = 0.0,
    ) -> None:  # fmt: skip
        self.params = params
        self._checks_pass = prearm_ok
        self._prearm_at_us = round(prearm_delay_s * 1e6)
        self._prearm_noted = False
        self._notify = notify
        self.armed = False
        self.mode = FlightMode.LOITER
        self.user_mode = FlightMode.LOITER
        self.failsafe = False
        self.land_detector = LandDetector()
        self.home_ned_m: tuple[float, float, float] | None = None
        self.nav = navigator.Navigator()
        self.setpoint: AttitudeSetpoint | PositionSetpoint | None = None
        self.setpoints_accepted = 0
        self.setpoints_rejected = 0
        self._last_sp_us = -(10**12)  # never
        self._armed_at_us = 0
        self._landed_since_us = 0
        self._took_off = False
        self._last_thrust = 0.0
        self._view: VehicleView | None = None
        self.clock = clock
        self.events: list[tuple[int, str]] = []  # (sim time us, text): what STATUSTEXT said
        self.battery = BatterySimulator()
        self._battery_level = BatteryLevel.OK

    # ---- state readers -------------------------------------------------------------------
    @property
    def landed(self) -> bool:
        return self.land_detector.landed

    @property
    def landed_state(self) -> LandedState:
        if self.landed:
            return LandedState.ON_GROUND
        if self.mode == FlightMode.TAKEOFF:
            return LandedState.TAKEOFF
        if self.mode == FlightMode.LAND or (self.mode == FlightMode.RTL and self.nav.descending):
            return LandedState.LANDING
        return LandedState.IN_AIR

    @property
    def last_setpoint_us(self) -> int:
        return self._last_sp_us

    def estimator_settled(self, now_us: int) -> bool:
        """SIH's EKF2 reports its full solution about when the heading check passes."""
        return now_us >= self._prearm_at_us

    def prearm_ok(self, now_us: int) -> bool:
        """PX4's pre-arm checks: passed once the estimator has settled after boot."""
        return self._checks_pass and now_us >= self._prearm_at_us

    def _say(self, severity: int, text: str) -> None:
        self.events.append((self.clock.now_us, text))
        self._notify(severity, text)

    def stream_ok(self, now_us: int) -> bool:
        """PX4 engages OFFBOARD when its last setpoint is recent (a >= 2 Hz stream); like PX4,
        one fresh setpoint is enough, which is what MAVSDK's set-then-start relies on."""
        return now_us - self._last_sp_us <= STREAM_MAX_GAP_US

    # ---- commands ------------------------------------------------------------------------
    def arm(self, now_us: int, force: bool) -> Result:
        if self.armed:
            return Result.ACCEPTED
        if not force:
            reason = self._prearm_failure(now_us)
            if reason:
                self._say(3, f"Arming denied: {reason}")
                return Result.TEMPORARILY_REJECTED  # as PX4's commander answers a refused arm
        self.armed, self._armed_at_us, self._took_off = True, now_us, False
        if self._view is not None:
            self.home_ned_m = self._view.pos_ned_m  # PX4 sets home where it arms
        self._say(6, "Armed")
        return Result.ACCEPTED

    def _prearm_failure(self, now_us: int) -> str | None:
        if not self._checks_pass:
            return "preflight checks failed"
        if not self.prearm_ok(now_us):
            return "heading estimate not stable"
        if self.mode.needs_rc:
            return "manual control lost (no RC)"
        if self.mode == FlightMode.OFFBOARD and not self.stream_ok(now_us):
            return "no offboard setpoints"
        return None

    def disarm(self, force: bool) -> Result:
        if self.armed and not force and not self.landed:
            self._say(3, "Disarming denied: not landed")
            return Result.DENIED
        self._disarm("commanded")
        return Result.ACCEPTED

    def _disarm(self, why: str) -> None:
        if self.armed:
            self._say(6, f"Disarmed ({why})")
        self.armed = False
        if self.failsafe:  # over: the intended mode is back (PX4 after an RTL: OFFBOARD, not armable)
            self.failsafe = False
            self.mode = self.user_mode

    def set_mode(self, mode: FlightMode, now_us: int) -> Result:
        if mode.needs_rc:
            self._say(3, f"Switching to {mode.name} denied: no RC")
            return Result.DENIED
        if mode == FlightMode.MISSION:
            return Result.DENIED  # no mission support in the mock
        if mode == FlightMode.OFFBOARD and not self.stream_ok(now_us):
            self._say(3, "Switching to Offboard denied: no setpoint stream")
            return Result.DENIED
        if mode == FlightMode.TAKEOFF:
            return self.takeoff(None)
        self._enter(mode)
        self.user_mode, self.failsafe = mode, False
        return Result.ACCEPTED

    def takeoff(self, alt_above_home_m: float | None) -> Result:
        if not self.armed or self._view is None:
            self._say(3, "Takeoff denied: disarmed")
            return Result.DENIED
        alt = self.params["MIS_TAKEOFF_ALT"] if alt_above_home_m is None else alt_above_home_m
        home_down = (self.home_ned_m or self._view.pos_ned_m)[2]
        self.nav.start_takeoff(self._view, home_down - alt, self.clock.now_us)
        self.mode = self.user_mode = FlightMode.TAKEOFF
        self.failsafe = False
        return Result.ACCEPTED

    def reposition(self, pos_ned_m: tuple[float, float, float]) -> Result:
        if not self.armed:
            return Result.DENIED
        self.mode = self.user_mode = FlightMode.LOITER
        self.failsafe = False
        self.nav.hold_at(pos_ned_m, None if self._view is None else self._view.yaw_rad)
        return Result.ACCEPTED

    def set_home(self, pos_ned_m: tuple[float, float, float]) -> None:
        self.home_ned_m = pos_ned_m

    def terminate(self) -> Result:
        self._say(0, "Flight termination")
        self._disarm("terminated")
        return Result.ACCEPTED

    def _enter(self, mode: FlightMode) -> None:
        self.mode = mode
        if self._view is None:
            return
        if mode in (FlightMode.LOITER, FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.LAND):
            # PX4 keeps the heading, and lands where it is (Navigator's Land: the current
            # position), not at the last place it held
            self.nav.hold_at(self._view.pos_ned_m, self._view.yaw_rad)
        elif mode == FlightMode.RTL:
            home = self.home_ned_m or self._view.pos_ned_m
            self.nav.start_rtl(self._view, home, -self.params["RTL_RETURN_ALT"] + home[2])

    def on_setpoint(self, setpoint: AttitudeSetpoint | PositionSetpoint, now_us: int) -> None:
        """A valid setpoint refreshes proof of life in every mode; OFFBOARD applies it."""
        self.setpoints_accepted += 1
        self._last_sp_us = now_us
        if isinstance(setpoint, AttitudeSetpoint) and setpoint.thrust is None:
            setpoint = AttitudeSetpoint(setpoint.q_ned_to_body, setpoint.rates_body_rad_s, self._last_thrust)
        self.setpoint = setpoint

    def on_rejected_setpoint(self, reason: str) -> None:
        self.setpoints_rejected += 1
        log.debug("setpoint rejected: %s", reason)

    # ---- control tick --------------------------------------------------------------------
    def update(self, now_us: int, view: VehicleView) -> ControlRequest:
        self._view = view
        was_landed = self.landed
        landed = self.land_detector.update(now_us, view.on_ground, view.speed_m_s)
        if not landed:
            self._took_off = True
        elif not was_landed:
            self._landed_since_us = now_us
        self._note_prearm(now_us)
        self._battery(now_us)
        self._auto_disarm(now_us)
        if now_us % FAILSAFE_CYCLE_US < 20_000:  # the control tick that starts a failsafe cycle
            self._check_offboard_loss(now_us)
        if self.mode == FlightMode.TAKEOFF and self.nav.takeoff_done(view):
            self.mode = FlightMode.LOITER
            self.nav.hold_at(view.pos_ned_m)  # where it is, as PX4 does, not the target
            if self.user_mode == FlightMode.TAKEOFF:
                self.user_mode = FlightMode.LOITER
        request = self._request(now_us, view)
        return request

    def _battery(self, now_us: int) -> None:
        """`firmware_sim.autopilot.battery`: PX4's battery simulator, its warnings and failsafe."""
        self.battery.update(now_us, self.armed, self.params)
        level = self.battery.level(self.params)
        if level <= self._battery_level:
            self._battery_level = level if not self.armed else self._battery_level
            return
        self._battery_level = level
        severity = 4 if level == BatteryLevel.LOW else 2  # MAV_SEVERITY_WARNING, _CRITICAL
        self._say(severity, f"{WARNINGS[level]}, {self.battery.remaining:.0%} left")
        action = LOW_BATTERY_ACTIONS.get(int(self.params["COM_LOW_BAT_ACT"]), {}).get(level)
        if action is not None and self.armed and not self.landed:
            self.failsafe = True
            self._enter(FlightMode.LAND if action == "land" else FlightMode.RTL)

    def _note_prearm(self, now_us: int) -> None:
        """PX4 says why it is not ready: SIH's heading estimate for a second or so after boot."""
        if self._prearm_noted:
            return
        if not self._checks_pass:
            self._prearm_noted = True
            self._say(4, "Preflight Fail: preflight checks failed")
        elif self._prearm_at_us > HEADING_NOTE_US and now_us >= HEADING_NOTE_US:
            self._prearm_noted = True
            self._say(4, "Preflight Fail: heading estimate not stable")

    @property
    def last_thrust(self) -> float:
        return self._last_thrust

    def record_thrust(self, thrust: float) -> None:
        self._last_thrust = thrust

    def _auto_disarm(self, now_us: int) -> None:
        if not (self.armed and self.landed):
            return
        if not self._took_off:
            limit_s, since = self.params["COM_DISARM_PRFLT"], self._armed_at_us
        else:
            limit_s, since = self.params["COM_DISARM_LAND"], self._landed_since_us
        if limit_s > 0 and now_us - since >= limit_s * 1e6:
            self._disarm("auto" if self._took_off else "no takeoff")

    def _check_offboard_loss(self, now_us: int) -> None:
        """Checked once per failsafe cycle: acts at the first cycle COM_OF_LOSS_T plus
        FAILSAFE_LATENCY_US after the last setpoint (PX4 SIH: 1.04-1.14 s for 1.0 s)."""
        if self.mode != FlightMode.OFFBOARD or not self.armed:  # disarmed: nothing to make safe
            return
        if now_us - FAILSAFE_LATENCY_US - self._last_sp_us <= self.params["COM_OF_LOSS_T"] * 1e6:
            return
        action = int(self.params["COM_OBL_RC_ACT"])
        self._say(4, "Failsafe activated: no offboard, action " + str(action))
        self.failsafe = True
        target = OFFBOARD_LOSS_ACTION.get(action, FlightMode.RTL)
        if target is not None:
            self._enter(target)
        elif action == DISARM_ACTION:
            self._disarm("offboard loss")
        else:
            self.terminate()

    def _request(self, now_us: int, view: VehicleView) -> ControlRequest:
        if not self.armed:
            return MOTORS_OFF
        if self.mode == FlightMode.OFFBOARD:
            return self._offboard_request(view)
        if self.landed and self.mode not in (FlightMode.TAKEOFF,):
            return IDLE
        p = self.params
        limits = navigator.Limits(
            p["MPC_TKO_SPEED"], p["MPC_LAND_SPEED"], p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"]
        )
        return self.nav.request(self.mode, view, limits, now_us)

    def _offboard_request(self, view: VehicleView) -> ControlRequest:
        sp = self.setpoint
        if isinstance(sp, AttitudeSetpoint):
            return ControlRequest(ControlKind.ATTITUDE, attitude=sp)
        if isinstance(sp, PositionSetpoint):
            yaw = view.yaw_rad if math.isnan(sp.yaw_rad) else sp.yaw_rad
            if (
                self.landed
                and all(math.isnan(v) or v >= 0 for v in sp.vel_ned_m_s)
                and all(math.isnan(z) or z >= view.pos_ned_m[2] for z in sp.pos_ned_m[2:])
            ):
                return IDLE  # nothing asks it to climb: stay down, as PX4 does
            # PX4's position controller limits OFFBOARD's vertical speed as every mode's
            # (mc_pos_control: MPC_Z_VEL_MAX_UP/DN); without it a 14 m step came down at up to 7 m/s
            up, down = self.params["MPC_Z_VEL_MAX_UP"], self.params["MPC_Z_VEL_MAX_DN"]
            return ControlRequest(ControlKind.POSITION, sp.pos_ned_m, sp.vel_ned_m_s, yaw,
                                  up_limit_m_s=up, down_limit_m_s=down)  # fmt: skip
        return IDLE
