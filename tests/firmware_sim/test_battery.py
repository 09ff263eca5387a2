"""The mock's battery, as PX4 SITL simulates it, and PX4's low-battery levels and failsafe."""

from firmware_sim.autopilot.battery import LOW_BATTERY_ACTIONS, BatteryLevel, BatterySimulator
from firmware_sim.autopilot.params import SPECS

PARAMS = {s.name: s.default for s in SPECS}


def test_full_while_disarmed_then_a_linear_drain_that_stops_at_the_minimum():
    b = BatterySimulator()
    assert b.update(5_000_000, False, PARAMS) == 1.0
    b.update(10_000_000, True, PARAMS)  # armed at 10 s
    assert b.update(25_000_000, True, PARAMS) == 0.75  # 15 s of PX4's 60 s drain
    assert b.update(100_000_000, True, PARAMS) == 0.5  # PX4's default floor: SIM_BAT_MIN_PCT 50
    assert b.update(101_000_000, False, PARAMS) == 1.0  # disarmed: full again, as SITL
    assert b.cell_voltage_v(PARAMS) == PARAMS["BAT1_V_CHARGED"]


def test_levels_follow_the_thresholds_and_the_action_table_is_px4s():
    b = BatterySimulator()
    params = PARAMS | {"SIM_BAT_MIN_PCT": 0.0, "SIM_BAT_DRAIN": 100.0}
    b.update(0, True, params)
    levels = [(b.update(round(t * 1e6), True, params), b.level(params))[1] for t in (80, 90, 94, 96)]
    assert levels == [BatteryLevel.OK, BatteryLevel.LOW, BatteryLevel.CRITICAL, BatteryLevel.EMERGENCY]
    assert LOW_BATTERY_ACTIONS[0] == {}  # PX4's default: warnings only
    assert LOW_BATTERY_ACTIONS[3] == {BatteryLevel.CRITICAL: "return", BatteryLevel.EMERGENCY: "land"}
