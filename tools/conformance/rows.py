"""The conformance table: one row per behaviour, the mock's figure against PX4's, a tolerance."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from tools.conformance.measures import STREAMS


@dataclass(frozen=True)
class Row:
    label: str
    mock: str
    px4: str
    tolerance: str
    ok: bool | None  # None: informational, no tolerance
    note: str = ""


Check = Callable[[Any, Any], bool]


def _abs(limit: float) -> Check:
    return lambda a, b: math.isfinite(a) and math.isfinite(b) and abs(a - b) <= limit


def _rel(fraction: float) -> Check:
    return lambda a, b: math.isfinite(a) and math.isfinite(b) and abs(a - b) <= fraction * abs(b)


def _same(a: Any, b: Any) -> bool:
    return a == b


# key, label, format, tolerance text, check (None: informational), note
SCALARS: tuple[tuple[str, str, str, str, Check | None, str], ...] = (
    ("clock_rate", "autopilot clock / the client's (durations and rates here: on the autopilot's)", "{:.3f}",
     "—", None, "PX4 SIH keeps the wall clock only as far as its CPU lets it"),
    ("prearm_s", "pre-arm OK after boot (its clock), s", "{:.2f}", "±1.5 s", _abs(1.5),
     "PX4 SIH: 4-6 s"),
    ("origin", "GPS_GLOBAL_ORIGIN on request", "{}", "same", _same, ""),
    ("heartbeat_10hz", "SET_MESSAGE_INTERVAL HEARTBEAT 10 Hz", "{}", "same", _same, ""),
    ("flight_sw", "AUTOPILOT_VERSION flight_sw_version", "{}", "—", None,
     "the SIH build has no git tag; the mock reports a release"),
    ("takeoff_modes", "modes after NAV_TAKEOFF", "{}", "same", _same, ""),
    ("takeoff_s", "NAV_TAKEOFF to AUTO_LOITER, s", "{:.1f}", "±25 %", _rel(0.25), ""),
    ("takeoff_height_m", "height above home 3 s after, m (5 asked)", "{:.2f}", "±0.3 m", _abs(0.3), ""),
    ("offboard_shown_s", "DO_SET_MODE OFFBOARD to HEARTBEAT showing it, s", "{:.2f}", "±0.6 s", _abs(0.6),
     "a 1 Hz HEARTBEAT: up to a second either way"),
    ("roll_t10_s", "10° roll step: to 10 %, s", "{:.3f}", "±0.04 s", _abs(0.04),
     "100 Hz ATTITUDE, 50 Hz setpoints: a run lands anywhere in two samples"),
    ("roll_rise_s", "10° roll step: rise 10-90 %, s", "{:.3f}", "±25 %", _rel(0.25), ""),
    ("roll_overshoot_pct", "10° roll step: overshoot, %", "{:.1f}", "±3 points", _abs(3.0), ""),
    ("roll_sine_rms_deg", "5° roll sine at 0.5 Hz: RMS error, deg", "{:.2f}", "±25 %", _rel(0.25), ""),
    ("hover_thrust", "hover thrust that held altitude", "{:.3f}", "±0.02", _abs(0.02), ""),
    ("accel_per_thrust", "upward acceleration per unit thrust, m/s²", "{:.1f}", "±10 %", _rel(0.10), ""),
    ("thrust_delay_s", "+0.1 thrust step: until vz moves, s", "{:.3f}", "±0.05 s", _abs(0.05), ""),
    ("velocity_consistency_m_s", "reported velocity vs its positions' derivative, RMS, m/s", "{:.3f}",
     "±0.05 m/s", _abs(0.05), "PX4 SIH's EKF; gcs.vehicle.velocity corrects it"),
    ("goto_peak_m_s", "position setpoint 3 m away: peak speed, m/s", "{:.2f}", "±20 %", _rel(0.20),
     "MPC_XY_P 0.95; speeds from its positions on its clock"),
    ("goto_half_s", "position setpoint 3 m away: until 0.5 m/s, s", "{:.2f}", "±0.1 s", _abs(0.1), ""),
    ("across_north_at_switch_m_s", "then a velocity across: speed toward the point at the switch, m/s",
     "{:.2f}", "—", None, "the next rows start from it"),
    ("across_north_fall_s", "velocity across: speed toward the point to a fifth, s", "{:.2f}", "±30 %",
     _rel(0.30), ""),
    ("across_north_after_m", "velocity across: distance flown on toward the point, m", "{:.2f}", "±35 %",
     _rel(0.35), "what the transit guard's rows allow for"),
    ("across_east_rise_s", "velocity across (1 m/s): to 90 %, s", "{:.2f}", "±40 %", _rel(0.40),
     "both estimators' velocity errors move it"),
    ("across_east_overshoot_pct", "velocity across: overshoot, %", "{:.0f}", "—", None,
     "an estimator's velocity error shows as overshoot"),
    ("stop_s", "velocity zero: until under 0.1 m/s, s", "{:.2f}", "—", None,
     "an airframe's bias, met by an integrator that starts at zero after attitude control, drifts it"),
    ("failsafe_text_s", "last setpoint to the failsafe STATUSTEXT, s", "{:.2f}", "±0.15 s", _abs(0.15),
     "a 10 Hz failsafe cycle in both: each lands anywhere in 1.04-1.14 s, plus the client's jitter"),
    ("failsafe_mode_s", "last setpoint to the new mode in HEARTBEAT, s", "{:.2f}", "±1.0 s", _abs(1.0),
     "a 1 Hz HEARTBEAT"),
    ("failsafe_mode", "mode after offboard loss", "{}", "same", _same, ""),
    ("land_result", "NAV_LAND during the failsafe (quick script)", "{}", "same", _same, ""),
    ("after_landing", "after the failsafe's landing", "{}", "same", _same, ""),
    ("rearm", "arm again, then", "{}", "same", _same, ""),
)  # fmt: skip


def _fmt(fmt: str, value: Any) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "—"
    return fmt.format(value)


def rows(mock: dict[str, Any], px4: dict[str, Any]) -> list[Row]:
    out = []
    for key, label, fmt, tol, check, note in SCALARS:
        a, b = mock.get(key), px4.get(key)
        ok = None if check is None or a is None or b is None else bool(check(a, b))
        out.append(Row(label, _fmt(fmt, a) if a is not None else "—", _fmt(fmt, b) if b is not None else "—",
                       tol, ok, note))  # fmt: skip
    ra, rb = mock.get("rates", {}), px4.get("rates", {})
    for name in STREAMS:
        a, b = ra.get(name, 0.0), rb.get(name, 0.0)
        ok = abs(a - b) <= max(0.10 * b, 0.21)  # ±10 %, and one message in the 5 s window
        out.append(Row(f"{name} rate, Hz", f"{a:.1f}", f"{b:.1f}", "±10 %", ok))
    only_px4 = sorted(set(rb) - set(ra) - set(STREAMS))
    only_mock = sorted(set(ra) - set(rb) - set(STREAMS))
    out.append(Row("other messages PX4 sends", "", ", ".join(only_px4) or "none", "—", None))
    out.append(Row("other messages only the mock sends", ", ".join(only_mock) or "none", "", "—", None))
    return out
