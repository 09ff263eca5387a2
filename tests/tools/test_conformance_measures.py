"""The conformance measures on synthetic traces: what the client's timing must not change."""

from __future__ import annotations

from types import SimpleNamespace

from tools.conformance.client import Trace
from tools.conformance.measures import (
    _modes_after,
    clock_rate,
    failsafe,
    on_autopilot_clock,
    prearm_after_boot_s,
)


def _attitude(t_client_s: float, boot_s: float) -> tuple[float, str, SimpleNamespace]:
    return (t_client_s, "ATTITUDE", SimpleNamespace(time_boot_ms=round(boot_s * 1000)))


def _heartbeat(t_client_s: float, main_mode: int, sub_mode: int) -> tuple[float, str, SimpleNamespace]:
    return (t_client_s, "HEARTBEAT", SimpleNamespace(custom_mode=main_mode << 16 | sub_mode << 24))


def test_pre_arm_is_timed_from_the_autopilots_boot_however_late_the_client_listened():
    for late_s in (0.0, 1.7):  # the client's clock starts late_s after the autopilot booted
        tr = Trace(messages=[_attitude(k * 0.1, late_s + k * 0.1) for k in range(100)])
        tr.marks |= {"first_heartbeat": 0.0, "prearm_ok": 4.3 - late_s}
        assert abs(prearm_after_boot_s(tr) - 4.3) < 1e-9


def test_the_autopilots_clock_rate_is_its_stamps_over_the_clients_seconds():
    tr = Trace(messages=[_attitude(k * 0.1, 5.0 + k * 0.09) for k in range(50)])
    assert abs(clock_rate(tr) - 0.9) < 1e-9


def test_a_heartbeat_still_showing_the_mode_before_the_command_is_not_what_it_led_to():
    posctl, takeoff, loiter = (3, 0), (4, 2), (4, 3)
    tr = Trace(messages=[_heartbeat(9.8, *posctl), _heartbeat(10.1, *posctl), _heartbeat(10.3, *takeoff),
                         _heartbeat(14.0, *loiter)])  # fmt: skip
    late = _modes_after(tr, 10.0, 15.0)
    tr.messages.pop(1)
    assert late == _modes_after(tr, 10.0, 15.0) and len(late) == 2


def test_the_failsafe_is_timed_on_the_autopilots_clock_through_a_stall_of_its_process():
    # 50 Hz stamps; at 0.5 s after the last setpoint the autopilot's process stalls 0.4 s and its
    # clock resumes where it stopped (the mock's pacer rebases): it acts 1.09 s after on its clock.
    stall_s, acts_s = 0.4, 1.09

    def client_s(boot_s: float) -> float:
        return boot_s + (stall_s if boot_s > 10.5 else 0.0)

    boots = [10.0 + k * 0.02 for k in range(150)]
    tr = Trace(messages=[_attitude(client_s(b), b) for b in boots])
    acted = client_s(10.0 + acts_s)
    text = SimpleNamespace(text="Failsafe activated")
    tr.messages += [(acted + 0.001, "STATUSTEXT", text), _heartbeat(acted + 0.005, 4, 5)]
    tr.messages.sort(key=lambda row: row[0])
    tr.marks["last_setpoint"] = 10.0
    text_s, mode_s, mode = failsafe(on_autopilot_clock(tr))
    assert abs(text_s - acts_s) < 0.01 and abs(mode_s - acts_s) < 0.01 and mode == "AUTO_RTL"


def test_every_instant_moves_onto_the_autopilots_clock_so_a_stall_drops_out_of_durations():
    # a stall of 0.4 s at 10.5 s on the autopilot's clock: the client saw 1.2 s from the command
    # to the answer, the autopilot spent 0.8 s; the whole trace's rate would have said ~1.06 s
    def client_s(boot_s: float) -> float:
        return boot_s + (0.4 if boot_s > 10.5 else 0.0)

    tr = Trace(messages=[_attitude(client_s(10.0 + k * 0.02), 10.0 + k * 0.02) for k in range(150)])
    tr.messages.append((client_s(10.8) + 0.001, "HEARTBEAT", SimpleNamespace(custom_mode=0)))
    tr.marks["command"] = 10.0
    tr.setpoints.append((10.0, 5.0, 0.0, 0.5))
    moved = on_autopilot_clock(tr)
    ((answer, _),) = moved.of("HEARTBEAT")
    assert abs(answer - moved.marks["command"] - 0.8) < 0.01
    assert moved.setpoints[0][0] == moved.marks["command"] and moved.setpoints[0][1:] == (5.0, 0.0, 0.5)
    assert abs((client_s(10.8) - 10.0) * clock_rate(tr) - 0.8) > 0.2  # the old measure missed it
