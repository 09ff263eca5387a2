"""The vehicle state machine against a hand-stepped fake autopilot, in lockstep."""

import math

import pytest
from fake_autopilot import FAKE_SITE, FakeAutopilot
from harness import Flight, config, fly_to_ready

from flightmath.geodesy import FrameTransform
from gcs.vehicle.commands import CommandRefused, CommandTimeout, PhaseTimeout, VehicleLost, VehicleUnseen
from gcs.vehicle.config import Phase
from gcs.vehicle.frames import SiteReference

pytestmark = pytest.mark.timeout(30)

FLOW = [
    Phase.DISCOVER, Phase.CONFIGURE, Phase.ARM, Phase.TAKEOFF, Phase.GOTO_START, Phase.READY,
]  # fmt: skip


def test_full_flow_discover_to_done_in_order():
    ap = FakeAutopilot(sysid=1)
    flight = Flight.make([config()], [ap])
    vehicle = flight.vehicles[0]
    fly_to_ready(flight)
    assert flight.phases[0] == FLOW
    # in order: TIMESYNC stream off (lockstep), four stream rates, arm, takeoff to
    # 488 m AMSL + 3 m (whatever its own origin's altitude), offboard
    assert [c[1] for c in ap.commands] == [511, 511, 511, 511, 511, 400, 22, 176]
    assert [c[3][:2] for c in ap.commands[:5]] == [
        (111.0, -1.0), (32.0, 20_000.0), (31.0, 20_000.0), (49.0, 1e6), (245.0, 200_000.0)
    ]  # fmt: skip
    assert ap.commands[6][3][6] == pytest.approx(491.0)
    assert math.dist(vehicle.telemetry.pos_ned_m, (2.0, 1.0, -3.0)) < 0.3

    vehicle.start_mission()
    assert vehicle.phase is Phase.MISSION

    def mission(t):
        vehicle.set_attitude_target((1, 0, 0, 0), 0.5)
        return t > 3.0

    flight.run(200, mission)
    assert ap.setpoints[-1][1] == "SET_ATTITUDE_TARGET"
    vehicle.request_land()
    flight.run(1500, lambda t: vehicle.phase is Phase.DONE)
    assert flight.phases[0][-2:] == [Phase.LANDING, Phase.DONE]
    assert ap.commands[-1][1] == 21 and not ap.armed and vehicle.error is None
    assert vehicle.clock_rate == pytest.approx(1.0, abs=0.01)  # lockstep: its clock is ours


def test_offboard_is_asked_only_after_half_a_second_of_setpoints():
    ap = FakeAutopilot(sysid=1)
    fly_to_ready(Flight.make([config()], [ap]))
    first_setpoint_s = ap.setpoints[0][0]
    offboard_s = next(t for t, cmd, *_ in ap.commands if cmd == 176)
    assert offboard_s - first_setpoint_s >= 0.5 - 1e-9
    # and the stream did not stop: one setpoint every period in between
    between = [t for t, _ in ap.setpoints if t <= offboard_s]
    assert len(between) >= 25


def test_timesync_answer_is_sent_after_the_periods_setpoints():
    ap = FakeAutopilot(sysid=1)
    flight = Flight.make([config()], [ap])
    fly_to_ready(flight)
    assert ap.timesync_answers[:3] == [20_000_000, 40_000_000, 60_000_000]
    # per period: the datagram carrying the answer is the last one the fake got
    order = ap.received
    last_sp = max(i for i, m in enumerate(order) if m == "SET_POSITION_TARGET_LOCAL_NED")
    assert order[last_sp + 1] == "TIMESYNC"


def test_a_refused_command_is_a_typed_error_naming_vehicle_and_command():
    aps = [FakeAutopilot(sysid=1, refuse={22: 2}), FakeAutopilot(sysid=2)]
    flight = Flight.make([config("leader1", 1), config("f2", 2)], aps)
    flight.run(400, lambda t: flight.vehicles[1].phase is Phase.READY)
    bad, good = flight.vehicles
    assert bad.phase is Phase.FAILED and good.phase is Phase.READY
    assert isinstance(bad.error, CommandRefused)
    assert "leader1" in str(bad.error) and "NAV_TAKEOFF (22)" in str(bad.error)
    assert "DENIED" in str(bad.error)
    assert [c[1] for c in aps[0].commands].count(22) == 1  # a refusal is not retried


def test_a_refused_arm_is_retried_while_pre_arm_settles_then_times_out_naming_it():
    """PX4 refuses to arm for 4-6 s after boot; the state machine keeps asking, once a second."""
    ap = FakeAutopilot(sysid=1, refuse_arm=True)
    flight = Flight.make([config("leader1", 1, prearm_timeout_s=3.0)], [ap])
    vehicle = flight.vehicles[0]
    flight.run(400, lambda t: vehicle.phase is Phase.FAILED)
    assert isinstance(vehicle.error, PhaseTimeout) and vehicle.error.phase == "ARM"
    assert "leader1: ARM timed out after 3 s waiting for arming" in str(vehicle.error)
    arms = [t for t, cmd, *_ in ap.commands if cmd == 400]
    assert len(arms) == 3 and arms[1] - arms[0] == pytest.approx(1.0, abs=0.05)

    ap = FakeAutopilot(sysid=1, refuse_arm=True)
    flight = Flight.make([config()], [ap])
    flight.run(250, lambda t: sum(cmd == 400 for _, cmd, *_ in ap.commands) == 2)
    ap.refuse_arm = False  # pre-arm passed
    fly_to_ready(flight)
    assert flight.phases[0] == FLOW


def test_a_take_off_px4_ends_short_of_the_start_height_goes_on_and_climbs_the_rest(caplog):
    """PX4 ends AUTO_TAKEOFF by its own acceptance and holds in AUTO_LOITER; 1.5 m short is
    beyond the state machine's own tolerance (0.8 m), so only PX4's word ends TAKEOFF there."""
    ap = FakeAutopilot(sysid=1, takeoff_short_m=1.5, takeoff_to_loiter=True)
    flight = Flight.make([config()], [ap])
    fly_to_ready(flight)
    assert flight.phases[0] == FLOW
    assert "PX4 ended its take-off 1.50 m below the start height" in caplog.text
    assert math.dist(flight.vehicles[0].telemetry.pos_ned_m, (2.0, 1.0, -3.0)) < 0.3


def test_a_take_off_stuck_short_times_out_naming_the_height_and_the_mode():
    ap = FakeAutopilot(sysid=1, takeoff_short_m=1.5)  # stays in AUTO_TAKEOFF, 1.5 m short
    flight = Flight.make([config(takeoff_timeout_s=5.0)], [ap])
    vehicle = flight.vehicles[0]
    flight.run(1000, lambda t: vehicle.phase is Phase.FAILED)
    assert isinstance(vehicle.error, PhaseTimeout) and vehicle.error.phase == "TAKEOFF"
    waiting = "waiting for the start height (3 m above the site; at 1.50 m, in AUTO_TAKEOFF)"
    assert waiting in str(vehicle.error)


def test_a_phase_limit_runs_on_the_vehicles_clock_too_up_to_three_times_ours():
    """An autopilot at half the wall clock's rate climbs on its own time: 30 s of its take-off
    limit are 60 s of ours. Stuck, it times out when its own clock has run the limit."""
    slow = FakeAutopilot(sysid=1, clock_rate=0.5, speed_m_s=0.06)  # within 0.8 m of 3 m in 37 s of ours
    flight = Flight.make([config()], [slow])
    fly_to_ready(flight, max_periods=6000)
    assert flight.phases[0] == FLOW

    assert flight.vehicles[0].clock_rate == pytest.approx(0.5, abs=0.01)

    stuck = FakeAutopilot(sysid=1, clock_rate=0.5, takeoff_short_m=1.5)
    flight = Flight.make([config(takeoff_timeout_s=5.0)], [stuck])
    vehicle = flight.vehicles[0]
    flight.run(2000, lambda t: vehicle.phase is Phase.FAILED)
    assert vehicle.phase is Phase.FAILED and vehicle.error.phase == "TAKEOFF"
    taken_off = next(t for t, cmd, *_ in stuck.commands if cmd == 22)
    assert 10.0 <= stuck.t_s - taken_off <= 10.2  # 5 s of its clock


def test_unacknowledged_command_is_retried_then_times_out():
    ap = FakeAutopilot(sysid=1, ignore_commands=frozenset({400}))
    flight = Flight.make([config()], [ap])
    vehicle = flight.vehicles[0]
    flight.run(400, lambda t: vehicle.phase is Phase.FAILED)
    arms = [(t, conf) for t, cmd, conf, _ in ap.commands if cmd == 400]
    assert [conf for _, conf in arms] == [0, 1, 2]
    assert arms[1][0] - arms[0][0] == pytest.approx(1.0, abs=0.03)
    assert isinstance(vehicle.error, CommandTimeout)
    assert "f1" in str(vehicle.error) and "not acknowledged after 3 x 1 s" in str(vehicle.error)


def test_silent_vehicle_is_lost_and_the_others_fly_on():
    aps = [FakeAutopilot(sysid=1), FakeAutopilot(sysid=2)]
    flight = Flight.make([config("a", 1, lost_after_s=2.0), config("b", 2)], aps)
    fly_to_ready(flight)
    aps[0].silent = True
    flight.run(400, lambda t: flight.vehicles[0].phase is Phase.LOST)
    lost, other = flight.vehicles
    assert lost.phase is Phase.LOST and isinstance(lost.error, VehicleLost)
    assert 2.0 < lost.error.silent_s <= 2.0 + 0.021  # declared on the first tick past 2 s
    assert other.phase is Phase.READY
    other.request_land()
    lost.request_land()  # no-op: a lost vehicle is left to its failsafe
    flight.run(1500, lambda t: other.phase is Phase.DONE)
    assert other.phase is Phase.DONE and lost.phase is Phase.LOST


def test_telemetry_without_heartbeats_keeps_a_vehicle():
    ap = FakeAutopilot(sysid=1)
    flight = Flight.make([config("a", 1, lost_after_s=2.0)], [ap])
    fly_to_ready(flight)
    ap.heartbeat_lost = True  # a lossy link can miss a 1 Hz HEARTBEAT for seconds
    flight.run(250, lambda t: False)  # 5 s
    assert flight.vehicles[0].phase is Phase.READY


def test_disarms_itself_when_the_autopilot_does_not():
    ap = FakeAutopilot(sysid=1, auto_disarm_s=None)
    flight = Flight.make([config(disarm_grace_s=1.0)], [ap])
    fly_to_ready(flight)
    flight.vehicles[0].request_land()
    flight.run(1500, lambda t: flight.vehicles[0].phase is Phase.DONE)
    assert flight.vehicles[0].phase is Phase.DONE
    assert ap.commands[-1][1] == 400 and ap.commands[-1][3][0] == 0.0


def test_sysid_is_adopted_from_the_first_autopilot_heartbeat():
    ap = FakeAutopilot(sysid=7)
    flight = Flight.make([config(sysid=None)], [ap])
    flight.run(20)
    assert flight.vehicles[0].sysid == 7 and flight.vehicles[0].phase is not Phase.DISCOVER


def test_land_before_arming_is_just_done():
    flight = Flight.make([config()], [FakeAutopilot(sysid=1)])
    vehicle = flight.vehicles[0]
    flight.run(50, lambda t: vehicle.phase is Phase.CONFIGURE)
    vehicle.request_land()
    assert vehicle.phase is Phase.DONE and vehicle.error is None


def test_land_before_the_first_heartbeat_is_unseen_not_done():
    flight = Flight.make([config()], [FakeAutopilot(sysid=1, silent=True)])
    vehicle = flight.vehicles[0]
    vehicle.request_land()  # e.g. Ctrl-C while discovering: it never flew, so it is not DONE
    assert vehicle.phase is Phase.UNSEEN and vehicle.phase.terminal
    assert isinstance(vehicle.error, VehicleUnseen)


def test_a_vehicle_never_heard_from_is_unseen_after_the_discovery_timeout():
    aps = [FakeAutopilot(sysid=1, silent=True), FakeAutopilot(sysid=2)]  # b's periods drive time
    flight = Flight.make([config("a", 1, discover_timeout_s=2.0), config("b", 2)], aps)
    flight.run(400, lambda t: flight.vehicles[0].phase is not Phase.DISCOVER)
    unseen, heard = flight.vehicles
    assert unseen.phase is Phase.UNSEEN and isinstance(unseen.error, VehicleUnseen)
    assert 2.0 < unseen.error.waited_s <= 2.0 + 0.021  # on the flight's (simulated) clock
    assert str(unseen.error).startswith("vehicle a: never heard: no heartbeat in 2.0")
    assert heard.phase not in (Phase.DISCOVER, Phase.UNSEEN)


def test_mission_only_from_ready():
    flight = Flight.make([config()], [FakeAutopilot(sysid=1)])
    with pytest.raises(ValueError, match="f1: cannot start the mission in DISCOVER"):
        flight.vehicles[0].start_mission()


def test_two_runs_send_identical_bytes():
    def run():
        aps = [FakeAutopilot(sysid=1), FakeAutopilot(sysid=2, spawn_ned_m=(0, 3, 0))]
        flight = Flight.make([config("a", 1), config("b", 2)], aps)
        fly_to_ready(flight)
        return flight.sent

    assert run() == run()


def test_reaches_ready_over_a_lossy_link_by_retrying():
    ap = FakeAutopilot(sysid=1)
    # A seed whose draws let every command through within its three tries: at 10 % loss each
    # way, 4 of the seeds 0-11 lose one command (or its ack) three times and fail the start,
    # with TIMESYNC requests at 2 Hz as at 10 Hz (2026-12-17; seed 4 did until the rate changed)
    flight = Flight.make([config()], [ap], loss=0.1, seed=2)
    fly_to_ready(flight)
    assert flight.phases[0] == FLOW
    counters = flight.links[0].channel.counters()
    assert counters.frames_lost > 10 and counters.lost_by_sysid.keys() == {1}
    assert any(conf > 0 for _, _, conf, _ in ap.commands)  # some command needed a retry


def test_nothing_arms_before_its_ekf_origin_places_it_in_the_mission_frame():
    ap = FakeAutopilot(sysid=1, sends_origin=False)
    flight = Flight.make([config(configure_timeout_s=2.0)], [ap])
    flight.run(200, lambda t: flight.vehicles[0].phase is Phase.FAILED)
    assert isinstance(flight.vehicles[0].error, PhaseTimeout)
    assert "CONFIGURE timed out after 2 s waiting for GPS_GLOBAL_ORIGIN" in str(flight.vehicles[0].error)
    assert 400 not in [c[1] for c in ap.commands]  # never armed


def test_without_a_site_the_first_vehicles_origin_is_the_mission_frame():
    """Each fake's origin is elsewhere; all fly to the same common start points, in a frame
    around the EKF origin of "a" (whose own origin is 0.6 m north of the fakes' world)."""
    aps = [
        FakeAutopilot(sysid=1),
        FakeAutopilot(sysid=2, spawn_ned_m=(0, 3, 0), origin_offset_ned_m=(-1.5, 4.0, -0.7)),
    ]
    site = SiteReference(adopt_from="a")
    flight = Flight.make([config("a", 1), config("b", 2)], aps, site=site)
    fly_to_ready(flight)
    a_origin = aps[0].origin
    assert site.site == a_origin and site.source == "EKF origin of a"
    for ap, v in zip(aps, flight.vehicles, strict=True):
        expected_world = FrameTransform.between(a_origin, FAKE_SITE).position((2.0, 1.0, -3.0))
        assert math.dist(ap.pos, expected_world) < 0.3
        assert math.dist(v.telemetry.pos_ned_m, (2.0, 1.0, -3.0)) < 0.3


def test_a_vehicle_waits_for_the_site_another_one_gives():
    aps = [FakeAutopilot(sysid=1, sends_origin=False), FakeAutopilot(sysid=2)]
    flight = Flight.make([config("a", 1), config("b", 2, configure_timeout_s=2.0)], aps,
                         site=SiteReference(adopt_from="a"))  # fmt: skip
    flight.run(200, lambda t: flight.vehicles[1].phase is Phase.FAILED)
    assert "waiting for the mission site (EKF origin of a)" in str(flight.vehicles[1].error)


def test_a_braked_vehicle_asks_its_autopilot_for_velocity_zero_until_the_next_attitude_setpoint():
    from gcs.mavlink.codec import Decoder

    ap = FakeAutopilot(sysid=1)
    flight = Flight.make([config()], [ap])
    vehicle = flight.vehicles[0]
    fly_to_ready(flight)
    vehicle.start_mission()
    vehicle.set_attitude_target((1, 0, 0, 0), 0.5)
    flight.run(5)
    vehicle.brake()
    flight.run(5)
    assert ap.setpoints[-1][1] == "SET_POSITION_TARGET_LOCAL_NED"
    decoder = Decoder()
    frames = [f for datagram in flight.sent[0][-5:] for f in decoder.decode(datagram)]
    sp = [f.msg for f in frames if f.msg_type == "SET_POSITION_TARGET_LOCAL_NED"][-1]
    assert sp.type_mask & 0b111 == 0b111 and not sp.type_mask & 0b111000  # position ignored, velocity used
    assert (sp.vx, sp.vy, sp.vz) == (0.0, 0.0, 0.0) and vehicle.phase is Phase.MISSION
    vehicle.set_attitude_target((1, 0, 0, 0), 0.5)
    flight.run(2)
    assert ap.setpoints[-1][1] == "SET_ATTITUDE_TARGET" and not vehicle.braking


def test_in_transit_a_vehicle_flies_the_transit_guards_velocity_until_it_is_withdrawn():
    """gcs.flight.transit_stage sets a velocity (common frame): READY sends it, velocity only,
    in the vehicle's own frame; withdrawn, the start point's position setpoint is back."""
    from gcs.mavlink.codec import Decoder

    ap = FakeAutopilot(sysid=1)
    flight = Flight.make([config()], [ap])
    vehicle = flight.vehicles[0]
    fly_to_ready(flight)
    assert vehicle.transit_target_ned_m == vehicle.config.start_ned_m
    vehicle.transit_velocity_ned_m_s = (0.25, -0.5, 0.125)
    flight.run(3)
    decoder = Decoder()

    def last_setpoint():
        frames = [f for datagram in flight.sent[0][-3:] for f in decoder.decode(datagram)]
        return [f.msg for f in frames if f.msg_type == "SET_POSITION_TARGET_LOCAL_NED"][-1]

    sp = last_setpoint()
    assert sp.type_mask & 0b111 == 0b111 and not sp.type_mask & 0b111000  # position ignored, velocity used
    expected = vehicle.frame.to_local.vector((0.25, -0.5, 0.125))
    assert math.dist((sp.vx, sp.vy, sp.vz), expected) < 1e-6
    vehicle.transit_velocity_ned_m_s = None
    flight.run(3)
    sp = last_setpoint()
    assert not sp.type_mask & 0b111 and math.dist((sp.x, sp.y, sp.z), vehicle.frame.to_local.position(
        vehicle.config.start_ned_m)) < 1e-5  # fmt: skip
    vehicle.start_mission()
    assert vehicle.transit_target_ned_m is None


def test_on_its_way_to_its_landing_spot_px4s_failsafe_lands_it_there_and_a_pilot_takes_it():
    """CLEARING flies OFFBOARD; PX4 taking the aircraft out of it on the way (AUTO: its battery
    failsafe holds, then lands) ends the clearing at once in our landing, not after the
    clearing's timeout; a manual mode is a pilot's, who keeps it (lost to the flight)."""
    aps = [FakeAutopilot(sysid=1), FakeAutopilot(sysid=2)]
    flight = Flight.make([config("a", 1), config("b", 2)], aps)
    fly_to_ready(flight)
    for v in flight.vehicles:
        north, east, down = v.config.start_ned_m
        v.request_land((north + 100.0, east, down))  # far: it would take seconds to get there
    flight.run(3)
    assert [v.phase for v in flight.vehicles] == [Phase.CLEARING, Phase.CLEARING]
    aps[0].main_mode, aps[0].sub_mode = 4, 3  # AUTO_LOITER: PX4's failsafe hold
    aps[1].main_mode, aps[1].sub_mode = 3, 0  # POSCTL: a pilot
    flight.run(60, lambda t: all(v.phase is not Phase.CLEARING for v in flight.vehicles))  # 1 Hz HEARTBEAT
    failsafe, piloted = flight.vehicles
    assert failsafe.phase is Phase.LANDING and aps[0].commands[-1][1] == 21  # MAV_CMD_NAV_LAND
    assert piloted.phase is Phase.LOST and "POSCTL" in str(piloted.error)
    assert 21 not in [cmd for _, cmd, _, _ in aps[1].commands]
    flight.run(1500, lambda t: failsafe.phase is Phase.DONE)
    assert failsafe.phase is Phase.DONE


def test_an_estimate_that_never_settles_on_the_landing_spot_lands_once_near_it_for_a_while():
    """CLEARING's stop is 0.1 m and 0.15 m/s; an estimate 0.2 m off (GPS: PX4's hold wanders
    0.1-0.6 m) is near as READY is judged (0.3 m, 0.3 m/s): it lands `clearing_settle_s` after
    it first came near, not after the 20 s clearing timeout."""
    ap = FakeAutopilot(sysid=1)
    flight = Flight.make([config()], [ap])
    vehicle = flight.vehicles[0]
    fly_to_ready(flight)
    ap.position_error_m = (0.2, 0.0, 0.0)
    flight.run(60)  # its 0.2 m reaches us
    vehicle.request_land(vehicle.config.start_ned_m)
    assert vehicle.phase is Phase.CLEARING
    start = flight.run(1, lambda t: False)
    end = flight.run(1000, lambda t: vehicle.phase is not Phase.CLEARING)
    assert vehicle.phase is Phase.LANDING
    assert vehicle.config.clearing_settle_s <= end - start < vehicle.config.clearing_settle_s + 0.1
