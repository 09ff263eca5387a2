"""The figures of a conformance trace: pure functions of what the client recorded."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from tools.conformance.client import ACROSS_E_M_S, RATE_WINDOW_S, ROLL_STEPS_DEG, TAKEOFF_HEIGHT_M, Trace

STREAMS = (
    "HEARTBEAT", "ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
    "ODOMETRY", "HIGHRES_IMU", "SYS_STATUS", "EXTENDED_SYS_STATE", "TIMESYNC", "GPS_RAW_INT",
    "VFR_HUD", "ALTITUDE", "ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED", "SYSTEM_TIME",
    "HOME_POSITION", "BATTERY_STATUS", "ESTIMATOR_STATUS", "VIBRATION",
)  # fmt: skip
RESULTS = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    None: "no ACK",
}
MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
AUTO = {2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}


def mode_name(main: int, sub: int) -> str:
    name = MAIN.get(main, str(main))
    return f"AUTO_{AUTO.get(sub, sub)}" if main == 4 else name


def _modes(tr: Trace, since: float, until: float = math.inf) -> list[tuple[float, str]]:
    seen: list[tuple[float, str]] = []
    for t, hb in tr.of("HEARTBEAT", since, until):
        name = mode_name((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF)
        if not seen or seen[-1][1] != name:
            seen.append((t, name))
    return seen


def clock_rate(tr: Trace) -> float:
    """The autopilot's clock against the client's over the trace (ATTITUDE time_boot_ms). PX4
    SIH paces itself to the wall clock only as far as its CPU lets it: 0.86 on a slow 2-core
    machine (2026-12-17), where its rise times came out 16 % long on the wall clock."""
    rows = tr.of("ATTITUDE")
    if len(rows) < 2 or rows[-1][0] - rows[0][0] < 1.0:
        return 1.0
    (t0, first), (t1, last) = rows[0], rows[-1]
    return (last.time_boot_ms - first.time_boot_ms) / 1000.0 / (t1 - t0)


def _clock_map(tr: Trace) -> Callable[[list[float]], list[float]] | None:
    """Client instants to the autopilot's clock, interpolated between the ATTITUDE stamps
    received around each; before the first and after the last, one second is one second.
    Unlike `clock_rate`, a stall is not averaged away."""
    rows = tr.of("ATTITUDE")
    if len(rows) < 2:
        return None
    received = np.array([at for at, _ in rows])
    stamps = np.array([m.time_boot_ms / 1000.0 for _, m in rows])

    def to(ts: list[float]) -> list[float]:
        t = np.asarray(ts, dtype=float)
        out = np.interp(t, received, stamps)
        before, after = t < received[0], t > received[-1]
        out[before] = stamps[0] + (t[before] - received[0])
        out[after] = stamps[-1] + (t[after] - received[-1])
        return list(out.tolist())

    return to


def on_autopilot_clock(tr: Trace) -> Trace:
    """The trace with every instant (receipts, commands, setpoints, targets, marks) moved onto
    the autopilot's clock (`_clock_map`): a duration measured on it is the autopilot's
    behaviour whatever the machine's load did to either process, a stall included: the mock's
    clock rebases past 0.25 s of lag (firmware_sim/clock/pacing.py), so a stall of the test's
    process delayed its failsafe on the wall clock though its own clock counted 1.0 s (a CI run
    of 2026-12-18: 1.45 s against PX4's 1.03). Scaling the client's durations by `clock_rate`,
    the whole trace's, averaged such a stall away."""
    to = _clock_map(tr)
    if to is None:
        return tr

    def moved(rows: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
        return [(t, *rest) for t, (_, *rest) in zip(to([r[0] for r in rows]), rows, strict=True)]

    return Trace(
        messages=moved(tr.messages), commands=moved(tr.commands), setpoints=moved(tr.setpoints),
        targets=moved(tr.targets), marks=dict(zip(tr.marks, to(list(tr.marks.values())), strict=True)),
        notes=tr.notes,
    )  # fmt: skip


def prearm_after_boot_s(tr: Trace) -> float:
    """When pre-arm first showed OK, on the autopilot's clock since its boot (the first ATTITUDE
    stamp at or after it). Not since the client's first HEARTBEAT: on a loaded machine PX4 SIH
    had booted well before the client listened (2.80 s after that HEARTBEAT, 2026-12-17)."""
    after = tr.of("ATTITUDE", tr.marks["prearm_ok"])
    return after[0][1].time_boot_ms / 1000.0 if after else math.nan


def _modes_after(tr: Trace, command: float, until: float) -> list[str]:
    """The modes a command led to: a HEARTBEAT sent before the autopilot switched, but arriving
    after the command, still shows the mode it was in (PX4 SIH under load, 2026-12-17)."""
    before = _modes(tr, -math.inf, command)
    shown = [name for _, name in _modes(tr, command, until)]
    if before and shown and shown[0] == before[-1][1] and len(shown) > 1:
        return shown[1:]
    return shown


def stream_rates(tr: Trace) -> dict[str, float]:
    start = tr.marks["rates"]
    counts = Counter(ty for t, ty, _ in tr.messages if start <= t < start + RATE_WINDOW_S)
    return {ty: n / RATE_WINDOW_S for ty, n in counts.items()}


def _series(tr: Trace, msg: str, since: float, until: float, field: str) -> tuple[np.ndarray, np.ndarray]:
    rows = tr.of(msg, since, until)
    return np.array([t for t, _ in rows]), np.array([getattr(m, field) for _, m in rows], float)


def roll_steps(tr: Trace) -> tuple[float, float, float]:
    """Mean (dead time to 10 %, rise 10-90 %, overshoot %) over the four roll transitions."""
    t, roll = _series(tr, "ATTITUDE", tr.marks["roll_steps"], tr.marks["roll_sine"], "roll")
    roll = np.degrees(roll)
    t10s, rises, overs = [], [], []
    for k in range(4):
        start = tr.marks["roll_steps"] + 1.5 * k
        a, b = ROLL_STEPS_DEG[k - 1], ROLL_STEPS_DEG[k]
        sel = (t >= start) & (t < start + 1.5)
        frac = (roll[sel] - a) / (b - a)
        ts = t[sel] - start
        if not len(frac) or frac.max() < 0.9:
            continue
        t10, t90 = ts[np.argmax(frac >= 0.1)], ts[np.argmax(frac >= 0.9)]
        t10s.append(t10)
        rises.append(t90 - t10)
        overs.append(100.0 * max(0.0, frac.max() - 1.0))
    if not rises:
        return math.nan, math.nan, math.nan
    return float(np.mean(t10s)), float(np.mean(rises)), float(np.mean(overs))


def roll_sine_rms_deg(tr: Trace) -> float:
    t, roll = _series(tr, "ATTITUDE", tr.marks["roll_sine"] + 1.0, tr.marks["sine_end"], "roll")
    sp_t = np.array([s[0] for s in tr.setpoints])
    sp_roll = np.array([s[1] for s in tr.setpoints])
    idx = np.clip(np.searchsorted(sp_t, t) - 1, 0, len(sp_t) - 1)
    return float(np.sqrt(np.mean((np.degrees(roll) - sp_roll[idx]) ** 2)))


def hover_thrust(tr: Trace) -> float:
    start = tr.marks["hover_window"]
    values = [s[3] for s in tr.setpoints if start <= s[0] < start + 2.0]
    return float(np.mean(values))


def thrust_step(tr: Trace) -> tuple[float, float]:
    """(upward acceleration per unit thrust, m/s^2; delay until vz moves, s) of +0.1 thrust.

    The acceleration from the height's curvature (a parabola through the step's last 0.35 s),
    not from vz: PX4 SIH's velocity estimate disagrees with its positions (the table's own row)."""
    start, end = tr.marks["thrust_step"], tr.marks["thrust_step_end"]
    t, vz = _series(tr, "LOCAL_POSITION_NED", start - 0.3, end + 0.1, "vz")
    _, z = _series(tr, "LOCAL_POSITION_NED", start - 0.3, end + 0.1, "z")
    _, stamp_ms = _series(tr, "LOCAL_POSITION_NED", start - 0.3, end + 0.1, "time_boot_ms")
    up_v, up = -vz, -z
    base = up_v[t < start].mean()
    sel = (t >= start + 0.25) & (t <= end)
    # the parabola over the samples' own stamps: arrival times jitter by the datagram's path
    curvature = np.polyfit(stamp_ms[sel] / 1000.0, up[sel], 2)[0]
    moved = t[(t >= start) & (up_v - base > 0.02)]
    return float(2.0 * curvature / 0.1), float(moved[0] - start) if len(moved) else math.nan


def velocity_consistency(tr: Trace) -> float:
    """RMS of (the position's derivative over 0.2 s − the reported velocity), horizontal, while
    the client flies offboard: a perfect estimator gives 0; PX4 SIH's does not."""
    t, x = _series(tr, "LOCAL_POSITION_NED", tr.marks["roll_steps"], tr.marks["sine_end"], "x")
    _, y = _series(tr, "LOCAL_POSITION_NED", tr.marks["roll_steps"], tr.marks["sine_end"], "y")
    _, vx = _series(tr, "LOCAL_POSITION_NED", tr.marks["roll_steps"], tr.marks["sine_end"], "vx")
    _, vy = _series(tr, "LOCAL_POSITION_NED", tr.marks["roll_steps"], tr.marks["sine_end"], "vy")
    k = 10
    dt = t[k:] - t[:-k]
    diffs = []
    for p, v in ((x, vx), (y, vy)):
        mean_v = np.convolve(v, np.ones(k + 1) / (k + 1), "valid")
        diffs.append((p[k:] - p[:-k]) / dt - mean_v[: len(dt)])
    return float(np.sqrt(np.mean(np.concatenate(diffs) ** 2)))


def _ground_velocity(tr: Trace, since: float, until: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, north, east) velocity from the reported positions' derivative (PX4 SIH's reported
    velocity carries its EKF's slow error, the table's own row), over three samples."""
    t, x = _series(tr, "LOCAL_POSITION_NED", since - 0.2, until + 0.2, "x")
    _, y = _series(tr, "LOCAL_POSITION_NED", since - 0.2, until + 0.2, "y")
    _, stamp_ms = _series(tr, "LOCAL_POSITION_NED", since - 0.2, until + 0.2, "time_boot_ms")
    own_s = stamp_ms / 1000.0  # its clock: arrival times jitter by the datagram's path
    box = np.ones(3) / 3
    vn, ve = (np.convolve(np.gradient(p, own_s), box, "same") for p in (x, y))
    sel = (t >= since) & (t <= until)
    return t[sel], vn[sel], ve[sel]


def _first(t: np.ndarray, cond: np.ndarray, start: float) -> float:
    return float(t[np.argmax(cond)] - start) if cond.any() else math.nan


def _overshoot_pct(v: np.ndarray, target: float) -> float:
    return 100.0 * max(0.0, float(v.max()) / target - 1.0) if len(v) else math.nan


def transit_setpoints(tr: Trace) -> dict[str, float]:
    """Figures of the position/velocity segment (`Client.position_and_velocity_setpoints`):
    the position setpoint 3 m north (peak speed, time to 0.5 m/s), then the switch to a velocity
    across (time for the north speed to fall to a fifth of its value at the switch, the north
    distance flown after it, the east speed's rise to 90 % and its overshoot), then the stop
    (time until under 0.1 m/s)."""
    m = tr.marks
    t, vn, _ = _ground_velocity(tr, m["goto"], m["across"])
    t2, vn2, ve2 = _ground_velocity(tr, m["across"], m["stop"])
    _, x = _series(tr, "LOCAL_POSITION_NED", m["across"], m["stop"], "x")
    t3, vn3, ve3 = _ground_velocity(tr, m["stop"], m["back"])
    v0 = float(vn2[0]) if len(vn2) else math.nan
    return {
        "goto_peak_m_s": float(vn.max()) if len(vn) else math.nan,
        "goto_half_s": _first(t, vn >= 0.5, m["goto"]),
        "across_north_at_switch_m_s": v0,
        "across_north_fall_s": _first(t2, vn2 <= 0.2 * v0, m["across"]),
        "across_north_after_m": float(x.max() - x[0]) if len(x) else math.nan,
        "across_east_rise_s": _first(t2, ve2 >= 0.9 * ACROSS_E_M_S, m["across"]),
        "across_east_overshoot_pct": _overshoot_pct(ve2, ACROSS_E_M_S),
        "stop_s": _first(t3, np.hypot(vn3, ve3) < 0.1, m["stop"]),
    }


def takeoff(tr: Trace) -> tuple[float, float, float]:
    """(s from NAV_TAKEOFF to AUTO_LOITER shown, height above home 3 s later, its maximum)."""
    home_z = tr.notes["home"].z
    _, z = _series(tr, "LOCAL_POSITION_NED", tr.marks["takeoff"], tr.marks["loiter"] + 3.0, "z")
    height = home_z - z
    return tr.marks["loiter"] - tr.marks["takeoff"], float(height[-1]), float(height.max())


def failsafe(tr: Trace) -> tuple[float, float, str]:
    """(s from the last setpoint to the failsafe STATUSTEXT, to the new mode in HEARTBEAT, mode)
    of a trace on the autopilot's clock (`on_autopilot_clock`): the failsafe counts COM_OF_LOSS_T
    on its own."""
    last = tr.marks["last_setpoint"]
    texts = [t for t, m in tr.of("STATUSTEXT", last) if "ailsafe" in m.text]
    modes = _modes(tr, last)
    after = next(((t, name) for t, name in modes if name != "OFFBOARD"), (math.nan, "none"))
    text_s = texts[0] - last if texts else math.nan
    return text_s, after[0] - last, after[1]


def measure(received: Trace) -> dict[str, Any]:
    """Every row's figure, by row key (see `rows.ROWS`): durations, rates and accelerations on
    the autopilot's clock (`on_autopilot_clock`)."""
    tr = on_autopilot_clock(received)
    home = tr.notes["home"]
    av = next((m for _, m in tr.of("AUTOPILOT_VERSION")), None)
    sw = av.flight_sw_version if av is not None else 0
    t10, rise, overshoot = roll_steps(tr)
    accel, accel_delay = thrust_step(tr)
    tko_s, tko_h, tko_max = takeoff(tr)
    fs_text, fs_mode_s, fs_mode = failsafe(tr)
    after_takeoff = " → ".join(_modes_after(tr, tr.marks["takeoff"], tr.marks["loiter"] + 0.5))
    figures = {
        "clock_rate": clock_rate(received),
        "rates": stream_rates(tr),  # per second of its clock
        "prearm_s": prearm_after_boot_s(tr),
        "origin": "sent" if tr.of("GPS_GLOBAL_ORIGIN") else "never",
        "home_offset_m": (home.x, home.y, home.z),
        "heartbeat_10hz": RESULTS.get(tr.notes["heartbeat_10hz"], "?"),
        "flight_sw": f"{sw >> 24 & 0xFF}.{sw >> 16 & 0xFF}.{sw >> 8 & 0xFF} (type {sw & 0xFF})",
        "takeoff_modes": after_takeoff,
        "takeoff_s": tko_s,
        "takeoff_height_m": tko_h,
        "takeoff_max_m": tko_max,
        "offboard_shown_s": tr.marks["offboard_shown"] - tr.marks["offboard_cmd"],
        "roll_t10_s": t10,
        "roll_rise_s": rise,
        "roll_overshoot_pct": overshoot,
        "roll_sine_rms_deg": roll_sine_rms_deg(tr),
        "hover_thrust": hover_thrust(tr),
        "accel_per_thrust": accel,
        "thrust_delay_s": accel_delay,
        "velocity_consistency_m_s": velocity_consistency(tr),
        "failsafe_text_s": fs_text,
        "failsafe_mode_s": fs_mode_s,
        "failsafe_mode": fs_mode,
        "after_landing": ("armed, " if _still_armed(tr) else "disarmed, ")
        + mode_name(*tr.notes["mode_after"]),
        "rearm": RESULTS.get(tr.notes["rearm"], "?"),
        "land_result": RESULTS.get(tr.notes.get("land"), "not sent"),
        "takeoff_height_target_m": TAKEOFF_HEIGHT_M,
    } | transit_setpoints(tr)
    return figures


def _still_armed(tr: Trace) -> bool:
    hb = [m for _, m in tr.of("HEARTBEAT", tr.marks["disarmed"])]
    return bool(hb and hb[-1].base_mode & 128)
