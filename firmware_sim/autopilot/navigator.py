"""Targets of PX4's automatic modes: takeoff, hold, land, return; position setpoints only."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from firmware_sim.autopilot.modes import FlightMode
from firmware_sim.autopilot.requests import ControlKind, ControlRequest, VehicleView

# PX4 SIH (docs/px4-conformance.md): it leaves the ground ~4 s after NAV_TAKEOFF (spool-up and
# its take-off ramp), declares the take-off done ~0.35 m short of the target and holds there.
TAKEOFF_ACCEPT_M = 0.35  # altitude error that ends AUTO.TAKEOFF (then AUTO.LOITER holds)
TAKEOFF_SPOOLUP_US = 4_000_000
RTL_ACCEPT_M = 1.0  # horizontal acceptance radius of the return leg
# PX4's landing speed profile (MPC_LAND_ALT1/ALT2): the descent limit above ALT1, the landing
# speed below ALT2, a blend between; over flat ground at down = 0.
LAND_ALT1_M, LAND_ALT2_M = 10.0, 5.0


@dataclass(frozen=True)
class Limits:
    takeoff_m_s: float
    land_m_s: float
    up_m_s: float
    down_m_s: float


class RtlPhase(Enum):
    CLIMB = "climb"
    RETURN = "return"
    DESCEND = "descend"


class Navigator:
    def __init__(self) -> None:
        self.hold_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.hold_yaw_rad = 0.0
        self.rtl_phase = RtlPhase.CLIMB
        self._rtl_home = (0.0, 0.0, 0.0)
        self._rtl_down_m = 0.0
        self._climb_at_us = 0
        self._ground_down_m = 0.0

    @property
    def descending(self) -> bool:
        return self.rtl_phase == RtlPhase.DESCEND

    def hold_at(self, pos_ned_m: tuple[float, float, float], yaw_rad: float | None = None) -> None:
        self.hold_ned_m = pos_ned_m
        if yaw_rad is not None:
            self.hold_yaw_rad = yaw_rad

    def start_takeoff(self, view: VehicleView, target_down_m: float, now_us: int) -> None:
        north, east, down = view.pos_ned_m
        self.hold_at((north, east, target_down_m), view.yaw_rad)
        self._ground_down_m = down
        self._climb_at_us = now_us + TAKEOFF_SPOOLUP_US

    def takeoff_done(self, view: VehicleView) -> bool:
        return abs(view.pos_ned_m[2] - self.hold_ned_m[2]) < TAKEOFF_ACCEPT_M

    def start_rtl(self, view: VehicleView, home: tuple[float, float, float], down_m: float) -> None:
        self.rtl_phase = RtlPhase.CLIMB
        self._rtl_home = home
        self._rtl_down_m = min(down_m, view.pos_ned_m[2])  # never descend to the return altitude
        self.hold_at((view.pos_ned_m[0], view.pos_ned_m[1], self._rtl_down_m), view.yaw_rad)

    def request(self, mode: FlightMode, view: VehicleView, limits: Limits, now_us: int = 0) -> ControlRequest:
        if mode == FlightMode.TAKEOFF:
            if now_us < self._climb_at_us:  # spooling up: stay on the ground
                north, east, _ = self.hold_ned_m
                return self._position((north, east, self._ground_down_m), limits.takeoff_m_s, limits.down_m_s)
            return self._position(self.hold_ned_m, limits.takeoff_m_s, limits.down_m_s)
        if mode == FlightMode.LAND:
            return self._land(limits, view)
        if mode == FlightMode.RTL:
            return self._rtl(view, limits)
        if mode == FlightMode.ALTCTL:
            # No sticks: hold altitude, brake horizontally, drift with the wind.
            return ControlRequest(
                ControlKind.POSITION,
                (math.nan, math.nan, self.hold_ned_m[2]),
                (0.0, 0.0, math.nan),
                self.hold_yaw_rad,
                limits.up_m_s,
                limits.down_m_s,
            )
        return self._position(self.hold_ned_m, limits.up_m_s, limits.down_m_s)

    def _position(self, pos: tuple[float, float, float], up: float, down: float) -> ControlRequest:
        return ControlRequest(
            ControlKind.POSITION, pos, yaw_rad=self.hold_yaw_rad, up_limit_m_s=up, down_limit_m_s=down
        )

    def _land(self, limits: Limits, view: VehicleView) -> ControlRequest:
        north, east, _ = self.hold_ned_m
        height = -view.pos_ned_m[2]
        blend = min(1.0, max(0.0, (height - LAND_ALT2_M) / (LAND_ALT1_M - LAND_ALT2_M)))
        speed = limits.land_m_s + blend * (max(limits.down_m_s, limits.land_m_s) - limits.land_m_s)
        return ControlRequest(
            ControlKind.POSITION,
            (north, east, math.nan),
            (math.nan, math.nan, speed),
            self.hold_yaw_rad,
            limits.up_m_s,
            speed,
        )

    def _rtl(self, view: VehicleView, limits: Limits) -> ControlRequest:
        home_n, home_e, _ = self._rtl_home
        if self.rtl_phase == RtlPhase.CLIMB and view.pos_ned_m[2] <= self._rtl_down_m + 0.5:
            self.rtl_phase = RtlPhase.RETURN
            self.hold_at((home_n, home_e, self._rtl_down_m))
        elif (
            self.rtl_phase == RtlPhase.RETURN
            and math.hypot(view.pos_ned_m[0] - home_n, view.pos_ned_m[1] - home_e) < RTL_ACCEPT_M
        ):
            self.rtl_phase = RtlPhase.DESCEND
        if self.rtl_phase == RtlPhase.DESCEND:
            return self._land(limits, view)
        return self._position(self.hold_ned_m, limits.up_m_s, limits.down_m_s)
