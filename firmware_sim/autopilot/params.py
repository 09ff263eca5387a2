"""The vehicle's parameters: PX4 names and defaults, plus SIM_* ones for the airframe."""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

INT32 = mavlink.MAV_PARAM_TYPE_INT32
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: float
    param_type: int = REAL32
    doc: str = ""


SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("MAV_SYS_ID", 1, INT32, "system id (takes effect after a reboot, as on PX4)"),
    ParamSpec("COM_OF_LOSS_T", 1.0, REAL32, "offboard setpoint timeout, s"),
    ParamSpec("COM_OBL_RC_ACT", 0, INT32, "offboard loss action, 0 Position ... 7 Disarm"),
    ParamSpec("COM_DISARM_PRFLT", 10.0, REAL32, "auto-disarm if no takeoff, s (<= 0 off)"),
    ParamSpec("COM_DISARM_LAND", 2.0, REAL32, "auto-disarm after landing, s (<= 0 off)"),
    ParamSpec("MPC_THR_HOVER", 0.5, REAL32, "controller's hover thrust estimate"),
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, REAL32, "default takeoff altitude above home, m"),
    ParamSpec("MPC_TKO_SPEED", 1.5, REAL32, "takeoff climb speed, m/s"),
    ParamSpec("MPC_LAND_SPEED", 0.7, REAL32, "landing descent speed, m/s"),
    ParamSpec("MPC_XY_CRUISE", 5.0, REAL32, "horizontal speed limit in auto modes, m/s"),
    ParamSpec("MPC_Z_VEL_MAX_UP", 3.0, REAL32, "climb speed limit, m/s"),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.5, REAL32, "descent speed limit, m/s"),
    ParamSpec("MPC_TILTMAX_AIR", 45.0, REAL32, "tilt limit of the position controller, deg"),
    ParamSpec("RTL_RETURN_ALT", 30.0, REAL32, "return altitude above home, m (PX4 SIH returned at 30 m)"),
    ParamSpec("MC_ROLL_P", 6.5, REAL32, "attitude P gain, 1/s"),
    ParamSpec("MC_PITCH_P", 6.5, REAL32, "attitude P gain, 1/s"),
    ParamSpec("MC_YAW_P", 2.8, REAL32, "attitude P gain, 1/s"),
    ParamSpec("MC_ROLLRATE_MAX", 220.0, REAL32, "deg/s"),
    ParamSpec("MC_PITCHRATE_MAX", 220.0, REAL32, "deg/s"),
    ParamSpec("MC_YAWRATE_MAX", 200.0, REAL32, "deg/s"),
    ParamSpec("SIM_MASS", 0.468, REAL32, "airframe mass, kg"),
    ParamSpec("SIM_DRAG", 0.1, REAL32, "linear drag K, N s/m"),
    ParamSpec("SIM_THR_HOVER", 0.5, REAL32, "true hover thrust: thrust 1 = m g / this"),
    ParamSpec("SIM_ATT_TAU", 0.08, REAL32, "first-order attitude time constant, s"),
    ParamSpec("SIM_WIND_N", 0.0, REAL32, "constant wind, north, m/s"),
    ParamSpec("SIM_WIND_E", 0.0, REAL32, "constant wind, east, m/s"),
    ParamSpec("SIM_WIND_D", 0.0, REAL32, "constant wind, down, m/s"),
    ParamSpec("SIM_DIST_EN", 0, INT32, "1: apply the paper's disturbance d(t)"),
    ParamSpec("SIM_BAT_DRAIN", 60.0, REAL32, "simulated battery: armed, 100 % to empty in this, s"),
    ParamSpec("SIM_BAT_MIN_PCT", 50.0, REAL32, "simulated battery: it stops draining here, %"),
    # The mock's own (PX4 has neither): a pack not fully charged, an estimator that lost GPS.
    ParamSpec("SIM_BAT_START_PCT", 100.0, REAL32, "mock: the pack's charge while disarmed, %"),
    ParamSpec("SIM_GPS_GLITCH", 0, INT32, "mock: 1 = the estimator reports a GPS glitch, no position"),
    ParamSpec("BAT1_N_CELLS", 4, INT32, "cells in series"),
    ParamSpec("BAT1_V_EMPTY", 3.6, REAL32, "cell voltage when empty, V"),
    ParamSpec("BAT1_V_CHARGED", 4.05, REAL32, "cell voltage when full, V"),
    ParamSpec("BAT_LOW_THR", 0.15, REAL32, "low battery warning below this fraction"),
    ParamSpec("BAT_CRIT_THR", 0.07, REAL32, "critical level below this fraction"),
    ParamSpec("BAT_EMERGEN_THR", 0.05, REAL32, "emergency level below this fraction"),
    ParamSpec("COM_LOW_BAT_ACT", 0, INT32, "0 warn, 2 land, 3 return at critical and land at emergency"),
)
_BY_NAME = {spec.name: spec for spec in SPECS}


class UnknownParamError(KeyError):
    pass


def wire_value(value: float, param_type: int) -> float:
    """PX4 sends integers byte-wise: the int32's bytes reinterpreted as a float32."""
    if param_type == INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def from_wire(value: float, param_type: int) -> float:
    if param_type == INT32:
        return float(struct.unpack("<i", struct.pack("<f", value))[0])
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


class ParamStore:
    """Values by name, in SPECS order; `on_change(name, value)` runs for every boot value and
    after every set."""

    def __init__(self, overrides: dict[str, float], on_change: Callable[[str, float], None]):
        self._values = {spec.name: float(spec.default) for spec in SPECS}
        self._on_change = on_change
        for name, value in overrides.items():
            self.set(name, value)
        for name in self._values.keys() - overrides.keys():
            on_change(name, self._values[name])  # defaults reach the live arrays too

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def set(self, name: str, value: float) -> None:
        if name not in self._values:
            raise UnknownParamError(name)
        spec = _BY_NAME[name]
        self._values[name] = float(int(value)) if spec.param_type == INT32 else float(value)
        self._on_change(name, self._values[name])

    @staticmethod
    def spec(name: str) -> ParamSpec:
        if name not in _BY_NAME:
            raise UnknownParamError(name)
        return _BY_NAME[name]

    @staticmethod
    def index_of(name: str) -> int:
        return list(_BY_NAME).index(name)

    @staticmethod
    def name_at(index: int) -> str:
        return SPECS[index].name

    def __len__(self) -> int:
        return len(SPECS)
