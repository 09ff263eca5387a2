"""PX4 flight modes and their MAVLink encoding (HEARTBEAT custom_mode, MAV_CMD_DO_SET_MODE)."""

from __future__ import annotations

from enum import Enum, IntEnum

from pymavlink.dialects.v20 import common as mavlink


class MainMode(IntEnum):
    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7


class AutoSubMode(IntEnum):
    NONE = 0
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


class FlightMode(Enum):
    """The modes this mock flies, each as its (main, sub) pair."""

    MANUAL = (MainMode.MANUAL, AutoSubMode.NONE)
    STABILIZED = (MainMode.STABILIZED, AutoSubMode.NONE)
    ACRO = (MainMode.ACRO, AutoSubMode.NONE)
    ALTCTL = (MainMode.ALTCTL, AutoSubMode.NONE)
    POSCTL = (MainMode.POSCTL, AutoSubMode.NONE)
    OFFBOARD = (MainMode.OFFBOARD, AutoSubMode.NONE)
    TAKEOFF = (MainMode.AUTO, AutoSubMode.TAKEOFF)
    LOITER = (MainMode.AUTO, AutoSubMode.LOITER)
    MISSION = (MainMode.AUTO, AutoSubMode.MISSION)
    RTL = (MainMode.AUTO, AutoSubMode.RTL)
    LAND = (MainMode.AUTO, AutoSubMode.LAND)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return int(main) << 16 | int(sub) << 24

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> FlightMode | None:
        return cls.from_main_sub((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)

    @classmethod
    def from_main_sub(cls, main: int, sub: int) -> FlightMode | None:
        if main != MainMode.AUTO:
            sub = AutoSubMode.NONE  # PX4 ignores the sub mode outside AUTO
        for mode in cls:
            if mode.value == (main, sub):
                return mode
        return None

    @property
    def base_mode_flags(self) -> int:
        """The MAV_MODE_FLAG bits PX4 adds for this mode (arming bit not included)."""
        f = mavlink
        flags = f.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        main = self.value[0]
        if main in (MainMode.AUTO, MainMode.OFFBOARD):
            flags |= f.MAV_MODE_FLAG_AUTO_ENABLED | f.MAV_MODE_FLAG_GUIDED_ENABLED
            flags |= f.MAV_MODE_FLAG_STABILIZE_ENABLED
        elif main == MainMode.POSCTL:
            flags |= f.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | f.MAV_MODE_FLAG_STABILIZE_ENABLED
            flags |= f.MAV_MODE_FLAG_GUIDED_ENABLED
        else:
            flags |= f.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            if main != MainMode.MANUAL:
                flags |= f.MAV_MODE_FLAG_STABILIZE_ENABLED
        return flags

    @property
    def needs_rc(self) -> bool:
        """Modes that fly from stick input; with no RC link PX4 refuses them."""
        return self in (FlightMode.MANUAL, FlightMode.STABILIZED, FlightMode.ACRO)


# COM_OBL_RC_ACT values -> the mode the failsafe switches to (None: special action). The mock
# has no RC, and without RC PX4 cannot fly the manual ones: Position goes straight to Return
# (measured on PX4 SIH), and so, by the same fallback, do Altitude and Stabilized.
OFFBOARD_LOSS_ACTION: dict[int, FlightMode | None] = {
    0: FlightMode.RTL,
    1: FlightMode.RTL,
    2: FlightMode.RTL,
    3: FlightMode.RTL,
    4: FlightMode.LAND,
    5: FlightMode.LOITER,
    6: None,  # terminate
    7: None,  # disarm
}
TERMINATE_ACTION = 6
DISARM_ACTION = 7
