"""The benchmark timing hook: latency per setpoint, deadlines per period, off by default."""

from gcs.flight.timing import TickTiming, compose_taps, message_id
from gcs.mavlink._dialect import mav
from gcs.mavlink.codec import Encoder


class FakeWall:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _local_position(seq: int = 0) -> bytes:
    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    m.seq = seq
    return bytes(mav.MAVLink_local_position_ned_message(0, 1.0, 2.0, 3.0, 0.0, 0.0, 0.0).pack(m))


def _setpoint() -> bytes:
    return Encoder().set_attitude_target(0, 1, (1.0, 0.0, 0.0, 0.0), 0.5)


def test_message_id_reads_the_header():
    assert message_id(_local_position()) == 32
    assert message_id(_setpoint()) == 82
    assert message_id(Encoder().heartbeat()) == 0


def test_latency_runs_from_the_newest_telemetry_to_each_setpoint():
    wall = FakeWall()
    timing = TickTiming(0.02, now=wall)
    tap = timing.tap("l1")
    tap("tx", 0.0, 1, _setpoint())  # no telemetry yet: not counted
    for k in range(3):
        wall.t = k * 0.02
        tap("rx", 0.0, 1, _local_position(k))
        wall.t += 0.001 * (k + 1)
        tap("tx", 0.0, 1, Encoder().heartbeat())  # not a setpoint
        tap("tx", 0.0, 1, _setpoint())
        timing.period(k * 0.02, wall.t, mission=True)
    r = timing.report()
    assert r.setpoints == 3
    assert abs(r.latency_median_ms - 2.0) < 1e-9 and abs(r.latency_max_ms - 3.0) < 1e-9
    assert r.periods == 3 and r.missed_deadlines == 0
    assert abs(r.rate_hz - 50.0) < 1e-9


def test_overruns_and_skipped_periods_are_missed_deadlines():
    timing = TickTiming(0.02, now=FakeWall())
    timing.period(0.00, 0.005, True)
    timing.period(0.02, 0.045, True)  # overran: 25 ms of work in a 20 ms period
    timing.period(0.08, 0.085, True)  # two periods skipped before it
    timing.period(0.10, 0.105, False)  # not a mission period: not counted
    r = timing.report()
    assert (r.periods, r.overruns, r.skipped, r.missed_deadlines) == (3, 1, 2, 3)


def test_cpu_per_period_counts_the_mission_periods_only():
    cpu = FakeWall()
    timing = TickTiming(0.02, now=FakeWall(), cpu=cpu)
    cpu.t = 5.0
    timing.period(0.0, 0.0, False)  # take-off: not counted
    for k in range(4):  # 1.5 ms of CPU per mission period, measured from the first one's end
        cpu.t += 0.0015
        timing.period(k * 0.02, k * 0.02, True)
    cpu.t += 1.0
    timing.period(0.1, 0.1, False)  # landing: not counted
    assert abs(timing.report().cpu_ms_per_period - 1.5) < 1e-9
    assert TickTiming(0.02).report().cpu_ms_per_period is None


def test_compose_taps_calls_each_and_none_is_none():
    seen: list[str] = []
    assert compose_taps(None, None) is None
    one = lambda d, t, s, raw: seen.append("a")  # noqa: E731
    assert compose_taps(None, one) is one
    both = compose_taps(one, lambda d, t, s, raw: seen.append("b"))
    assert both is not None
    both("rx", 0.0, 1, b"")
    assert seen == ["a", "b"]


def test_an_empty_report_has_no_figures():
    r = TickTiming(0.02).report()
    assert r.periods == 0 and r.latency_p99_ms is None and r.rate_hz == 0.0
