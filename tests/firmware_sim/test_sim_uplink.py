"""Impairments of what vehicles receive: the inbound queue on a fake clock, PX4's offboard-loss
failsafe when the uplink goes dead, and lockstep runs impaired both ways replaying exactly."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from test_sim_lockstep import PERIOD_MS, _command, flight_script, lockstep_session

from firmware_sim.autopilot.modes import FlightMode
from firmware_sim.clock.sim_clock import SimClock
from firmware_sim.config import ImpairmentConfig
from firmware_sim.mavlink import codec
from firmware_sim.mavlink.impairments import ImpairedQueue
from firmware_sim.mavlink.link import UdpLink

M = mavlink
CLIENT = ("127.0.0.1", 40000)


class _Inbound:
    """A link with a clean outbox and an impaired inbox, on a clock the test moves."""

    def __init__(self, config: ImpairmentConfig, exempt: bool = False) -> None:
        self.clock = SimClock()
        self.delivered: list[tuple[int, bytes, tuple[str, int]]] = []
        self.wakes = 0
        self.link = UdpLink(
            "v1/api",
            ("127.0.0.1", 0),
            ("127.0.0.1", 14540),
            outbox=ImpairedQueue(ImpairmentConfig(), (0, 0, 0, 0)),
            inbox=ImpairedQueue(config, (0, 0, 0, 1)),
            clock=self.clock,
            on_datagram=lambda link, data: self.delivered.append((self.clock.now_us, data, link.remote)),
            wake=self._wake,
            rx_exempt=codec.is_timesync if exempt else None,
        )

    def _wake(self) -> None:
        self.wakes += 1

    def at(self, now_us: int) -> None:
        self.clock.now_us = now_us
        self.link.deliver_due(now_us)


def test_the_inbox_delays_a_datagram_and_its_sender_counts_only_once_it_arrives() -> None:
    rx = _Inbound(ImpairmentConfig(latency_ms=5.0))
    rx.link.datagram_received(b"setpoint", CLIENT)
    assert rx.delivered == [] and rx.wakes == 1  # the fleet's loop must look at 5 ms
    assert rx.link.remote == ("127.0.0.1", 14540) and rx.link.counters.rx_datagrams == 0
    assert rx.link.inbox.next_release_us == 5000
    rx.at(4999)
    assert rx.delivered == []
    rx.at(5000)
    assert rx.delivered == [(5000, b"setpoint", CLIENT)] and rx.link.counters.rx_datagrams == 1


def test_the_inbox_drops_what_is_lost_without_moving_the_reply_address() -> None:
    rx = _Inbound(ImpairmentConfig(outages_s=((0.0, 1.0),)))
    rx.link.datagram_received(b"lost", CLIENT)
    rx.at(1_000_000)
    assert rx.delivered == [] and rx.link.inbox.dropped == 1
    assert rx.link.remote == ("127.0.0.1", 14540) and rx.link.counters.rx_datagrams == 0
    rx.link.datagram_received(b"through", CLIENT)  # the outage is over
    assert rx.delivered == [(1_000_000, b"through", CLIENT)]


def test_lockstep_answers_skip_the_inbox_and_nothing_else_does() -> None:
    rx = _Inbound(ImpairmentConfig(latency_ms=50.0), exempt=True)
    answer = codec.encode(M.MAVLink_timesync_message(1, 2), sysid=255, compid=190, seq=0)
    heartbeat = codec.encode(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), sysid=255, compid=190, seq=1)
    assert codec.is_timesync(answer) and not codec.is_timesync(heartbeat)
    assert codec.is_timesync(M.MAVLink_timesync_message(1, 2).pack(M.MAVLink(None)))
    rx.link.datagram_received(answer, CLIENT)
    rx.link.datagram_received(heartbeat, CLIENT)
    assert [d for _, d, _ in rx.delivered] == [answer]
    rx.at(50_000)
    assert [d for _, d, _ in rx.delivered] == [answer, heartbeat]


# ---- over UDP, in lockstep -----------------------------------------------------------------
OFFBOARD_TICK, OUTAGE_S = 390, (9.0, 10.5)


def offboard_script(i: int, t_s: float) -> list[M.MAVLink_message]:
    """Arm, take off, then attitude setpoints every period and OFFBOARD, for ever."""
    tick = round(t_s * 1000 / PERIOD_MS)
    if tick == 25:
        return [_command(i, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)]
    if tick == 30:
        return [_command(i, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, *[math.nan] * 4)]
    out = []
    if tick >= 380:  # after PX4 SIH's 4 s on the ground and the climb
        out.append(M.MAVLink_set_attitude_target_message(0, i + 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5))
    if tick == OFFBOARD_TICK:
        out.append(_command(i, M.MAV_CMD_DO_SET_MODE, 1, 6, 0))
    return out


def _modes_through(uplink: ImpairmentConfig) -> tuple[FlightMode, FlightMode, list[tuple[int, str]], int]:
    """The mode just before the outage and at its end, the STATUSTEXT events, inbound drops."""
    with lockstep_session(1, 2000, offboard_script, uplink_impairment=uplink) as (fleet, client):
        client.run_until(OUTAGE_S[0])
        before = fleet.truth(0).mode
        client.run_until(OUTAGE_S[1])
        after = fleet.truth(0).mode
        events = fleet.run(lambda: list(fleet.fleet.vehicles[0].commander.events))
        dropped = fleet.counters(0).rx_impairment_dropped
        assert fleet.fleet.lockstep.timeouts == 0  # the lockstep answers got through
    return before, after, events, dropped


@pytest.mark.timeout(60)
def test_a_dead_uplink_in_offboard_fails_safe_to_return() -> None:
    before, after, events, dropped = _modes_through(ImpairmentConfig(outages_s=(OUTAGE_S,)))
    assert before is FlightMode.OFFBOARD
    assert after is FlightMode.RTL
    failsafes = [t_us for t_us, text in events if text.startswith("Failsafe activated: no offboard")]
    assert len(failsafes) == 1, events
    # COM_OF_LOSS_T (1 s) and a tick after the last setpoint that got through, a period before the cut
    assert 1.0 <= failsafes[0] / 1e6 - (OUTAGE_S[0] - PERIOD_MS / 1000) <= 1.15  # SIH: 1.04-1.14
    assert dropped == round((OUTAGE_S[1] - OUTAGE_S[0]) * 1000 / PERIOD_MS)  # one setpoint a period


@pytest.mark.timeout(60)
def test_a_slow_but_steady_uplink_keeps_offboard() -> None:
    """The control: the same flight with every setpoint 60 ms late and some lost stays OFFBOARD."""
    before, after, _, dropped = _modes_through(ImpairmentConfig(latency_ms=60.0, loss_prob=0.2))
    assert before is FlightMode.OFFBOARD and after is FlightMode.OFFBOARD
    assert dropped > 0


def _impaired_run(seed: int) -> tuple[list[list[bytes]], list[object]]:
    down = ImpairmentConfig(loss_prob=0.05, latency_ms=15, jitter_ms=10, duplicate_prob=0.05)
    up = ImpairmentConfig(
        loss_prob=0.1, burst_len=4.0, latency_ms=10, jitter_ms=30, duplicate_prob=0.1, reorder_prob=0.1
    )
    with lockstep_session(
        2, 2000, flight_script, seed, impairment=down, uplink_impairment=up, paper_disturbance=True
    ) as (fleet, client):
        client.run_until(10.2)
        truths = [fleet.truth(i) for i in range(2)]
        counters = [fleet.counters(i) for i in range(2)]
        assert truths[0].armed and truths[0].pos_ned_m[2] < -1.0  # it really flew
        assert counters[0].rx_impairment_dropped > 0 and counters[0].rx_impairment_duplicated > 0
        assert fleet.fleet.lockstep.timeouts == 0
    return client.received, [*truths, *counters]


@pytest.mark.timeout(90)
def test_lockstep_runs_impaired_both_ways_replay_exactly_for_a_seed() -> None:
    first, first_state = _impaired_run(7)
    second, second_state = _impaired_run(7)
    assert first == second  # every datagram the client got, byte for byte
    assert first_state == second_state  # and where the vehicles are: the uplink acted the same
    _, other_state = _impaired_run(8)
    assert other_state != first_state
