"""A deterministic, tick-driven state machine for one vehicle.

Nothing here runs by itself: the orchestrator feeds every inbound frame to `on_message` and
calls `on_tick(now_s)` once per control period; both return the frames to send. Given the
same inputs in the same order the outputs are identical, which keeps lockstep flights
bit-for-bit reproducible.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Sequence
from typing import ClassVar

from gcs.clock import Clock
from gcs.mavlink import ids
from gcs.mavlink.codec import (
    Encoder,
    Frame,
    arm_params,
    land_params,
    message_interval_params,
    px4_set_mode_params,
    request_message_params,
    takeoff_params,
)
from gcs.vehicle.clock_sync import ClockSync
from gcs.vehicle.commands import (
    AutopilotTookOver,
    CommandRefused,
    CommandStep,
    PendingCommand,
    PhaseTimeout,
    VehicleError,
    VehicleLost,
    VehicleUnseen,
    px4_mode_name,
)
from gcs.vehicle.config import Phase, VehicleConfig
from gcs.vehicle.frames import SiteReference, VehicleFrame
from gcs.vehicle.telemetry import Quat, TelemetryTracker, Vec3, VehicleTelemetry

log = logging.getLogger(__name__)


ORIGIN_REQUEST_PERIOD_S = 1.0
# Refusals that pre-arm checks still settling give; ARM retries them until its timeout.
_RETRYABLE = (ids.MAV_RESULT_TEMPORARILY_REJECTED, ids.MAV_RESULT_DENIED, ids.MAV_RESULT_FAILED)


_AUTO_LOITER = (ids.PX4_MAIN_MODE_AUTO, ids.PX4_AUTO_SUB_MODE_LOITER)


class Vehicle:
    """`frame` places this vehicle's own local frame in the mission's (`gcs.vehicle.frames`);
    without one, its own EKF origin is the site."""

    def __init__(
        self, config: VehicleConfig, clock: Clock, encoder: Encoder | None = None,
        frame: VehicleFrame | None = None,
    ) -> None:  # fmt: skip
        self.config = config
        self._clock = clock
        self._enc = encoder or Encoder()
        self.sysid: int | None = config.sysid
        frame = frame or VehicleFrame(config.name, SiteReference(adopt_from=config.name))
        self._tracker = TelemetryTracker(config.sysid or 0, frame, config.velocity_bias_tau_s)
        self.phase = Phase.DISCOVER
        self.error: VehicleError | None = None
        self._phase_since_s = clock.now_s()
        self._phase_since_vehicle_s: float | None = None  # the vehicle's latest stamp then
        self._stamps_first: tuple[float, float] | None = None  # (ours, the vehicle's) first stamp
        self._stamps_last: tuple[float, float] | None = None
        self._queue: deque[tuple[int, tuple[float, ...]]] = deque()
        self._pending: PendingCommand | None = None
        self._last_gcs_heartbeat_s = float("-inf")
        self.clock_sync = ClockSync()  # this vehicle's clock and link latency (TIMESYNC)
        self._last_timesync_s = float("-inf")
        self._last_frame_s: float | None = None  # any frame from this vehicle, our clock
        self._stream_since_s: float | None = None  # GOTO_START: first setpoint sent
        self._offboard_requested = False
        self._arm_retry_at_s: float | None = None  # ARM: a refused arm is sent again then
        self._arm_sent = False  # ARM: the arm command is out (or was accepted)
        self._origin_asked_s = float("-inf")  # CONFIGURE: last REQUEST_MESSAGE for the origin
        self._landed_armed_since_s: float | None = None
        self._land_spot_ned: Vec3 | None = None  # CLEARING: where to descend from (common frame)
        self._near_spot_since_s: float | None = None  # CLEARING: first near it (as READY is judged)
        self._land_hold_local: Vec3 | None = None  # LANDING: held in OFFBOARD until NAV_LAND is taken
        self._disarm_on_touchdown = False  # the operator's abort: no grace once on the ground
        self.cleared_to_arm = True  # the flight's pre-flight gate holds it False until all pass
        self._disarm_sent = False
        self._attitude_sp: tuple[Quat, float] | None = None
        self.braking = False  # MISSION: velocity zero on the autopilot's estimate, not the setpoint
        # GOTO_START, READY, CLEARING: fly this velocity (common frame), not the point
        # (gcs.flight.transit_stage)
        self.transit_velocity_ned_m_s: Vec3 | None = None
        self._period_ts1_ns: int | None = None  # the request to answer
        self._last_period_ns: int | None = None  # the latest request seen
        self.pending_period_s: float | None = None  # lockstep: period end this vehicle reported

    # --- what the orchestrator reads -------------------------------------------------------
    @property
    def name(self) -> str:
        return self.config.name

    @property
    def clock_rate(self) -> float | None:
        """How fast the vehicle's clock ran against ours, from its first stamp to its latest
        (PX4 SITL below 1 when short of CPU); None over less than 5 s. A reboot restarts it."""
        if self._stamps_first is None or self._stamps_last is None:
            return None
        ours = self._stamps_last[0] - self._stamps_first[0]
        theirs = self._stamps_last[1] - self._stamps_first[1]
        return theirs / ours if ours >= 5.0 and theirs > 0.0 else None

    @property
    def telemetry(self) -> VehicleTelemetry:
        return self._tracker.telemetry

    @property
    def frame(self) -> VehicleFrame:
        return self._tracker.frame

    @property
    def stale_samples(self) -> int:
        """Telemetry samples dropped as older than the newest of their type (`gcs.vehicle.freshness`)."""
        return self._tracker.freshness.stale

    def sample_age_s(self, now_s: float) -> float:
        """How long ago (our clock) the latest position was measured; 0 until the clock is synced."""
        stamp = self.telemetry.pos_time_s
        if stamp is None or not self.clock_sync.synced:
            return 0.0
        return max(0.0, now_s - self.clock_sync.to_local_s(stamp))

    @property
    def transit_target_ned_m(self) -> Vec3 | None:
        """The point the autopilot flies it to, common frame: its start point (GOTO_START,
        READY) or its landing spot (CLEARING); None in the other phases."""
        if self.phase in (Phase.GOTO_START, Phase.READY):
            return self.config.start_ned_m
        return self._land_spot_ned if self.phase is Phase.CLEARING else None

    @property
    def active(self) -> bool:
        """Still flying its part: not DONE, LOST or FAILED (the summary's "who finished")."""
        return not self.phase.terminal

    # --- what the orchestrator asks for ----------------------------------------------------
    def start_mission(self) -> None:
        if self.phase is not Phase.READY:
            raise ValueError(f"vehicle {self.name}: cannot start the mission in {self.phase.name}")
        self._enter(Phase.MISSION)

    def set_attitude_target(self, q_wxyz: Sequence[float], thrust: float) -> None:
        """This tick's setpoint in MISSION; the last one is repeated until replaced."""
        q = tuple(float(x) for x in q_wxyz)
        self._attitude_sp = (q, float(thrust))  # type: ignore[assignment]
        self.braking = False

    def brake(self) -> None:
        """In MISSION, until the next attitude setpoint: stop and hold still on the autopilot's
        own estimate (a velocity setpoint of zero in OFFBOARD), for when our view of the
        aircraft is too old to fly it on (gcs.flight.stale_watch). No mode change, so the next
        setpoint takes over at once."""
        self.braking = True

    def request_land(self, spot_ned_m: Vec3 | None = None) -> None:
        """Land from any flying phase (and from FAILED while armed); no-op when terminal. A
        vehicle never heard from ends UNSEEN: reporting it DONE would claim it flew and landed.
        `spot_ned_m`: the common frame's point to descend from (gcs.flight.landing_spots); a
        vehicle in OFFBOARD (READY, MISSION) flies there first at its height, CLEARING."""
        armed = self.telemetry.armed
        if spot_ned_m is not None and self.phase in (Phase.READY, Phase.MISSION):
            self._land_spot_ned, self._near_spot_since_s = spot_ned_m, None
            self._enter(Phase.CLEARING)
            return
        if self.phase is Phase.DISCOVER and self.telemetry.last_heartbeat_s is None:
            self._fail(VehicleUnseen(self.name, self._clock.now_s() - self._phase_since_s))
        elif self.phase in (Phase.DISCOVER, Phase.CONFIGURE) and not armed:
            self._enter(Phase.DONE)
        elif not self.phase.terminal and self.phase not in (Phase.LANDING, Phase.CLEARING):
            self._enter(Phase.LANDING)
        elif self.phase is Phase.FAILED and armed:
            self._enter(Phase.LANDING)  # keeps `error`: the flight still failed

    def abort(self) -> None:
        """The operator's abort: land now, straight down, and disarm the moment it is down."""
        self._disarm_on_touchdown = True
        if self.phase is Phase.CLEARING:
            self._enter(Phase.LANDING)
        else:
            self.request_land()

    def take_period_response(self) -> bytes | None:
        """Lockstep: the TIMESYNC answer for `pending_period_s`, to send after this tick's
        setpoints and commands (it releases the fleet into the next period)."""
        if self._period_ts1_ns is None:
            return None
        ts1 = self._period_ts1_ns
        self._period_ts1_ns = None
        self.pending_period_s = None
        return self._enc.timesync(self._own_ns(), ts1)

    # --- inputs ----------------------------------------------------------------------------
    def on_message(self, frame: Frame) -> list[bytes]:
        """Feed one inbound frame; returns immediate replies (a realtime TIMESYNC answer)."""
        if frame.compid != ids.MAV_COMP_ID_AUTOPILOT1:
            return []
        if self.sysid is None:
            if frame.msg_type != "HEARTBEAT" or frame.msg.autopilot == ids.MAV_AUTOPILOT_INVALID:
                return self._timesync(frame) if frame.msg_type == "TIMESYNC" else []
            self.sysid = frame.sysid
            self._tracker.set_sysid(frame.sysid)
        if frame.sysid != self.sysid:
            return []
        self._last_frame_s = self._clock.now_s()
        stamp = self.telemetry.time_s
        self._tracker.apply(frame.msg_type, frame.msg, self._last_frame_s)
        if self.telemetry.time_s is not None and self.telemetry.time_s != stamp:
            self._stamps_last = (self._last_frame_s, self.telemetry.time_s)
            self._stamps_first = self._stamps_first or self._stamps_last
        if frame.msg_type == "COMMAND_ACK":
            self._on_ack(frame.msg)
        elif frame.msg_type == "TIMESYNC":
            return self._timesync(frame)
        return []

    def on_tick(self, now_s: float) -> list[bytes]:
        """One control period: advance the phase; returns the frames to send, in order."""
        if self.phase.terminal and self.phase is not Phase.FAILED:
            return []
        out: list[bytes] = []
        if now_s - self._last_gcs_heartbeat_s >= self.config.gcs_heartbeat_period_s:
            self._last_gcs_heartbeat_s = now_s
            out.append(self._enc.heartbeat())
        if now_s - self._last_timesync_s >= self.config.timesync_period_s:
            self._last_timesync_s = now_s
            out.append(self._enc.timesync(0, self.clock_sync.request(now_s)))
        if self.phase is Phase.FAILED:
            return out  # keep our heartbeat going so the autopilot keeps its GCS link
        try:
            self._check_alive(now_s)
            out += self._PHASES[self.phase](self, now_s)
        except VehicleError as err:
            self._fail(err)
        return out

    # --- plumbing --------------------------------------------------------------------------
    def _own_ns(self) -> int:
        return max(1, round(self._clock.now_s() * 1e9))  # tc1 must be non-zero

    def _timesync(self, frame: Frame) -> list[bytes]:
        msg = frame.msg
        if msg.tc1 != 0:  # an answer: to our request (the clock sync), or to someone else's
            self.clock_sync.on_answer(msg.tc1, msg.ts1, self._clock.now_s())
            return []
        if self.config.lockstep:
            # PX4 (and the mock) also stream TIMESYNC requests at 10 Hz; one that repeats a
            # period already reported is not a new period end, so it must not tick us twice.
            if self._last_period_ns is not None and msg.ts1 <= self._last_period_ns:
                return []
            self._last_period_ns = msg.ts1
            self._period_ts1_ns = msg.ts1
            self.pending_period_s = msg.ts1 / 1e9
            return []
        return [self._enc.timesync(self._own_ns(), msg.ts1)]

    def _on_ack(self, msg) -> None:
        if self._pending is not None and msg.command == self._pending.command:
            self._pending.on_ack(msg.result, self._clock.now_s())

    def _enter(self, phase: Phase) -> None:
        log.info("vehicle %s: %s -> %s", self.name, self.phase.name, phase.name)
        self.phase = phase
        self._phase_since_s = self._clock.now_s()
        self._phase_since_vehicle_s = self.telemetry.time_s
        self._queue.clear()
        self._pending = None
        if phase is Phase.CONFIGURE:
            rate = self.config.control_rate_hz
            streams: dict[int, float] = {}
            if self.config.lockstep:
                # A streamed request can overtake the rest of its period's telemetry and tick
                # us early; only the fleet's period-end requests should.
                streams[ids.MSG_ID_TIMESYNC] = 0.0
            streams |= {ids.MSG_ID_LOCAL_POSITION_NED: rate, ids.MSG_ID_ATTITUDE_QUATERNION: rate}
            # PX4 streams its origin only when it changes: at 1 Hz we learn of a reset in 1 s.
            streams[ids.MSG_ID_GPS_GLOBAL_ORIGIN] = 1.0
            streams.update(self.config.extra_streams_hz)
            self._queue.extend(message_interval_params(m, hz) for m, hz in streams.items())
        elif phase is Phase.ARM:
            self._arm_retry_at_s, self._arm_sent = None, False
            if not self.telemetry.armed and self.telemetry.px4_main_mode == ids.PX4_MAIN_MODE_OFFBOARD:
                # PX4 left in OFFBOARD by a failsafe landing refuses to arm until the mode changes.
                self._queue.append(px4_set_mode_params(ids.PX4_MAIN_MODE_AUTO, ids.PX4_AUTO_SUB_MODE_LOITER))
        elif phase is Phase.TAKEOFF:
            self._queue.append(takeoff_params(self._start_amsl_m(), self.config.start_yaw_ned_rad))
        elif phase is Phase.LANDING:
            self._queue.append(land_params())
            self._landed_armed_since_s = None
            self._disarm_sent = False
            # Until PX4 takes NAV_LAND (over a lossy link, tries later), OFFBOARD would fly the
            # last attitude setpoint on: hold where the landing began instead.
            pos, local = self.telemetry.pos_ned_m, self.frame.to_local
            self._land_hold_local = None if pos is None or local is None else local.position(pos)

    def _fail(self, err: VehicleError) -> None:
        # The flight names every aircraft never heard from in one line (gcs.flight.discovery),
        # so one error per vehicle would only repeat it.
        unseen = isinstance(err, VehicleUnseen)
        log.log(logging.INFO if unseen else logging.ERROR, "%s (in %s)", err, self.phase.name)
        self.error = err
        self._queue.clear()
        self._pending = None
        if unseen:
            self.phase = Phase.UNSEEN
        elif isinstance(err, VehicleLost):
            self.phase = Phase.LOST
        else:
            self.phase = Phase.FAILED

    def _check_alive(self, now_s: float) -> None:
        tel = self.telemetry
        last = tel.last_heartbeat_s
        if last is None:
            limit = self.config.discover_timeout_s
            if limit is not None and now_s - self._phase_since_s > limit:
                raise VehicleUnseen(self.name, now_s - self._phase_since_s)
        elif now_s - (self._last_frame_s or last) > self.config.lost_after_s:
            # Any frame shows the link is up (PX4 and QGroundControl count every frame): on a
            # lossy link a 1 Hz HEARTBEAT can be missing for seconds while telemetry flows.
            raise VehicleLost(self.name, now_s - (self._last_frame_s or last))
        if self.phase in (Phase.READY, Phase.MISSION) and tel.px4_main_mode != ids.PX4_MAIN_MODE_OFFBOARD:
            # A failsafe (PX4: offboard loss -> AUTO_RTL) or a pilot has the vehicle now.
            raise AutopilotTookOver(self.name, tel.px4_main_mode, tel.px4_sub_mode)
        ours_or_px4s = (ids.PX4_MAIN_MODE_OFFBOARD, ids.PX4_MAIN_MODE_AUTO)  # AUTO: `_clearing` lands it
        if self.phase is Phase.CLEARING and tel.px4_main_mode not in ours_or_px4s:
            raise AutopilotTookOver(self.name, tel.px4_main_mode, tel.px4_sub_mode)  # a pilot

    def _commands(self, now_s: float) -> tuple[bool, list[bytes]]:
        """Run the phase's command queue one at a time; True once all were accepted."""
        if self._pending is not None:
            step = self._pending.step(now_s)
            if step is CommandStep.WAIT:
                return False, []
            if step is CommandStep.RESEND:
                return False, [self._send_pending(now_s)]
            self._pending = None
        if not self._queue:
            return True, []
        command, params = self._queue.popleft()
        self._pending = PendingCommand(self.name, command, params, self.config.command)
        return False, [self._send_pending(now_s)]

    def _send_pending(self, now_s: float) -> bytes:
        p = self._pending
        assert p is not None and self.sysid is not None
        confirmation = p.sent(now_s)
        return self._enc.command_long(self.sysid, p.command, p.params, confirmation=confirmation)

    def _timed_out(self, now_s: float, limit_s: float, waiting_for: str) -> None:
        """A phase's limit runs out on our clock and on the vehicle's: PX4 SITL on a loaded
        machine runs slow (PX4 SIH at 0.86 of the wall clock here, 2026-12-17), and its take-off
        then takes longer on ours. A vehicle whose stamps stop gets three times the limit."""
        ours = now_s - self._phase_since_s
        if ours <= limit_s:
            return
        start, latest = self._phase_since_vehicle_s, self.telemetry.time_s
        if start is not None and latest is not None and latest - start <= limit_s and ours <= 3 * limit_s:
            return
        raise PhaseTimeout(self.name, self.phase.name, limit_s, waiting_for)

    def _start_local(self) -> Vec3:
        """The start point in the vehicle's own frame, the one its setpoints are in."""
        to_local = self.frame.to_local
        assert to_local is not None, "CONFIGURE waits for the frame"
        return to_local.position(self.config.start_ned_m)

    def _start_amsl_m(self) -> float:
        """NAV_TAKEOFF's altitude: PX4 reads it as AMSL, and local down is origin altitude
        minus altitude, so every vehicle climbs to the start point's height, whatever its home."""
        origin = self.frame.origin
        assert origin is not None, "CONFIGURE waits for the frame"
        return origin.alt_m - self._start_local()[2]

    def _hold_start(self, now_s: float) -> bytes:
        assert self.sysid is not None
        if self.transit_velocity_ned_m_s is not None:
            return self._transit_velocity(now_s)
        return self._enc.set_position_target_local_ned(
            int(now_s * 1000),
            self.sysid,
            self._start_local(),
            (0.0, 0.0, 0.0),
            self.config.start_yaw_ned_rad,
        )

    def _transit_velocity(self, now_s: float) -> bytes:
        """The transit guard's velocity, in the vehicle's own frame (its axes may turn a little
        against the common frame's far from the site)."""
        v, to_local = self.transit_velocity_ned_m_s, self.frame.to_local
        assert v is not None and to_local is not None and self.sysid is not None
        ms, yaw = int(now_s * 1000), self.config.start_yaw_ned_rad
        return self._enc.set_position_target_local_ned(ms, self.sysid, None, to_local.vector(v), yaw)

    # --- phases ----------------------------------------------------------------------------
    def _discover(self, now_s: float) -> list[bytes]:
        if self.telemetry.last_heartbeat_s is not None:
            self._enter(Phase.CONFIGURE)
            return self._configure(now_s)
        return []

    def _configure(self, now_s: float) -> list[bytes]:
        done, out = self._commands(now_s)
        tel = self.telemetry
        known = tel.pos_ned_m is not None and tel.q_wxyz is not None  # position: needs the frame
        if done and known:
            self._enter(Phase.ARM)
            return out + self._arm(now_s)
        if tel.origin_lat_lon_alt is None:
            waiting = "GPS_GLOBAL_ORIGIN (the vehicle's EKF origin)"
            if done and now_s - self._origin_asked_s >= ORIGIN_REQUEST_PERIOD_S:
                # PX4 streams it once, when its EKF gets an origin: a lost frame is asked for
                # again; the ACK is not waited for (FAILED while the EKF has no origin yet).
                self._origin_asked_s = now_s
                assert self.sysid is not None
                command, params = request_message_params(ids.MSG_ID_GPS_GLOBAL_ORIGIN)
                out.append(self._enc.command_long(self.sysid, command, params))
        elif not self.frame.known:
            waiting = f"the mission site ({self.frame.reference.source})"
        else:
            waiting = "position and attitude"
        self._timed_out(now_s, self.config.configure_timeout_s, waiting)
        return out

    def _arm(self, now_s: float) -> list[bytes]:
        """Pre-arm first (PX4 passes 4-6 s after boot), then arm; a refusal while the checks
        settle is retried until `prearm_timeout_s`, and the timeout names the failing check."""
        try:
            done, out = self._commands(now_s)
        except CommandRefused as err:
            if err.command != ids.MAV_CMD_COMPONENT_ARM_DISARM or err.result not in _RETRYABLE:
                raise
            log.info("vehicle %s: %s; trying again", self.name, err)
            self._pending, self._arm_sent = None, False
            self._arm_retry_at_s = now_s + self.config.command.timeout_s
            done, out = True, []
        if done and self._arm_sent:
            self._enter(Phase.TAKEOFF)
            return out + self._commands(now_s)[1]
        tel = self.telemetry
        retry_due = self._arm_retry_at_s is None or now_s >= self._arm_retry_at_s
        if done and tel.prearm_ok is not False and retry_due and self.cleared_to_arm:
            self._arm_sent = True
            self._queue.append(arm_params(True))
            out += self._commands(now_s)[1]
        if not self.cleared_to_arm:  # the flight's gate holds it: its clock starts when cleared
            self._phase_since_s, self._phase_since_vehicle_s = now_s, self.telemetry.time_s
            return out
        last = tel.preflight_text or ("pre-arm checks not passed" if tel.prearm_ok is False else "")
        waiting = "arming" + (f" (last: {last!r})" if last else "")
        self._timed_out(now_s, self.config.prearm_timeout_s, waiting)
        return out

    def _takeoff(self, now_s: float) -> list[bytes]:
        """Done at the start height, or when PX4 ends its take-off short of it by its own
        acceptance (AUTO_LOITER, armed, in the air): GOTO_START flies the rest."""
        done, out = self._commands(now_s)
        tel = self.telemetry
        pos = tel.pos_ned_m
        target_down = self.config.start_ned_m[2]
        mode = (tel.px4_main_mode, tel.px4_sub_mode)
        in_air = tel.landed_state == ids.MAV_LANDED_STATE_IN_AIR  # not a stale on-ground LOITER
        px4_done = tel.armed and in_air and mode == _AUTO_LOITER
        if done and pos is not None:
            short_m = pos[2] - target_down
            if short_m <= self.config.takeoff_tolerance_m or px4_done:
                if short_m > self.config.takeoff_tolerance_m:
                    log.warning("vehicle %s: PX4 ended its take-off %.2f m below the start height; "
                                "GOTO_START climbs the rest", self.name, short_m)  # fmt: skip
                self._enter(Phase.GOTO_START)
                return out + self._goto_start(now_s)
        height = "no position yet" if pos is None else f"at {-pos[2]:.2f} m"
        waiting = f"the start height ({-target_down:g} m above the site; {height}, in {px4_mode_name(*mode)})"
        self._timed_out(now_s, self.config.takeoff_timeout_s, waiting)
        return out

    def _goto_start(self, now_s: float) -> list[bytes]:
        out = [self._hold_start(now_s)]
        if self._stream_since_s is None:
            self._stream_since_s = now_s
            self._offboard_requested = False
        if not self._offboard_requested and now_s - self._stream_since_s >= self.config.prestream_s:
            self._offboard_requested = True
            self._queue.append(px4_set_mode_params(ids.PX4_MAIN_MODE_OFFBOARD))
        done, cmds = self._commands(now_s)
        out += cmds
        offboard = self.telemetry.px4_main_mode == ids.PX4_MAIN_MODE_OFFBOARD
        if done and self._offboard_requested and offboard and self._at_start():
            self._enter(Phase.READY)
        else:
            self._timed_out(now_s, self.config.goto_start_timeout_s, "the start point")
        return out

    def _at_start(self) -> bool:
        tel = self.telemetry
        if tel.pos_ned_m is None or tel.speed_m_s is None:
            return False
        err = sum((p - s) ** 2 for p, s in zip(tel.pos_ned_m, self.config.start_ned_m, strict=True)) ** 0.5
        return err <= self.config.start_tolerance_m and tel.speed_m_s <= self.config.start_speed_m_s

    def _ready(self, now_s: float) -> list[bytes]:
        return [self._hold_start(now_s)]

    def _mission(self, now_s: float) -> list[bytes]:
        if self._attitude_sp is None:
            return [self._hold_start(now_s)]  # no command yet: keep offboard alive safely
        assert self.sysid is not None
        if self.braking:
            still = (0.0, 0.0, 0.0)
            yaw = self.config.start_yaw_ned_rad
            return [self._enc.set_position_target_local_ned(int(now_s * 1000), self.sysid, None, still, yaw)]
        q, thrust = self._attitude_sp
        return [self._enc.set_attitude_target(int(now_s * 1000), self.sysid, q, thrust)]

    def _clearing(self, now_s: float) -> list[bytes]:
        spot = self._land_spot_ned
        tel = self.telemetry
        assert spot is not None and self.sysid is not None and self.frame.to_local is not None
        if tel.px4_main_mode == ids.PX4_MAIN_MODE_AUTO:
            # PX4's failsafe took it on the way (its battery: hold, then land; `_check_alive`
            # hands it to a pilot): the landing goes on, on the spot PX4 holds
            log.warning("%s: PX4 left OFFBOARD for %s on the way to its landing spot: landing where it is",
                        self.name, px4_mode_name(tel.px4_main_mode, tel.px4_sub_mode))  # fmt: skip
            self._enter(Phase.LANDING)
            return []
        local = self.frame.to_local.position(spot)
        ms, yaw, still = int(now_s * 1000), self.config.start_yaw_ned_rad, (0.0, 0.0, 0.0)
        out = [self._transit_velocity(now_s) if self.transit_velocity_ned_m_s is not None
               else self._enc.set_position_target_local_ned(ms, self.sysid, local, still, yaw)]  # fmt: skip
        if self._stopped_at(spot, now_s):
            self._enter(Phase.LANDING)
            return out
        if now_s - self._phase_since_s > self.config.clearing_timeout_s:
            log.warning("%s: not at its landing spot after %g s: landing where it is", self.name,
                        self.config.clearing_timeout_s)  # fmt: skip
            self._enter(Phase.LANDING)
        return out

    def _stopped_at(self, spot: Vec3, now_s: float) -> bool:
        """At rest on its landing spot (within clearing_tolerance_m, under clearing_speed_m_s);
        or near it as READY is judged, clearing_settle_s after it first came near: on GPS, PX4's
        hold wanders 0.1-0.6 m at 0.05-0.5 m/s estimated (PX4 SIH, 2026-12-18), and the tight
        stop may never come."""
        tel, c = self.telemetry, self.config
        if tel.pos_ned_m is None or tel.speed_m_s is None:
            return False
        off = ((tel.pos_ned_m[0] - spot[0]) ** 2 + (tel.pos_ned_m[1] - spot[1]) ** 2) ** 0.5
        if off <= c.clearing_tolerance_m and tel.speed_m_s <= c.clearing_speed_m_s:
            return True
        if off > c.start_tolerance_m or tel.speed_m_s > c.start_speed_m_s:
            return False
        if self._near_spot_since_s is None:
            self._near_spot_since_s = now_s
        if now_s - self._near_spot_since_s < c.clearing_settle_s:
            return False
        log.info("%s: %.2f m from its landing spot at %.2f m/s, %g s after it first came near: landing",
                 self.name, off, tel.speed_m_s, c.clearing_settle_s)  # fmt: skip
        return True

    def _landing(self, now_s: float) -> list[bytes]:
        done, out = self._commands(now_s)
        hold = self._land_hold_local
        if hold is not None and self.telemetry.px4_main_mode == ids.PX4_MAIN_MODE_OFFBOARD:
            assert self.sysid is not None
            yaw = self.config.start_yaw_ned_rad
            out.append(self._enc.set_position_target_local_ned(int(now_s * 1000), self.sysid, hold,
                                                               (0.0, 0.0, 0.0), yaw))  # fmt: skip
        if not done:
            return out
        tel = self.telemetry
        if self._landed():
            if not tel.armed:
                self._enter(Phase.DONE)
                return out
            if self._landed_armed_since_s is None:
                self._landed_armed_since_s = now_s
            waited = now_s - self._landed_armed_since_s
            grace = 0.0 if self._disarm_on_touchdown else self.config.disarm_grace_s
            if not self._disarm_sent and waited >= grace:
                self._disarm_sent = True  # PX4 normally auto-disarms; this is the fallback
                self._queue.append(arm_params(False))
                out += self._commands(now_s)[1]
        self._timed_out(now_s, self.config.landing_timeout_s, "landed and disarmed")
        return out

    def _landed(self) -> bool:
        tel = self.telemetry
        if tel.landed_state != ids.MAV_LANDED_STATE_UNDEFINED:
            return tel.landed_state == ids.MAV_LANDED_STATE_ON_GROUND
        height, speed = tel.height_above_home_m, tel.speed_m_s
        return (
            height is not None and speed is not None and height < self.config.landed_height_m and speed < 0.2
        )

    _PHASES: ClassVar[dict[Phase, Callable[[Vehicle, float], list[bytes]]]] = {
        Phase.DISCOVER: _discover,
        Phase.CONFIGURE: _configure,
        Phase.ARM: _arm,
        Phase.TAKEOFF: _takeoff,
        Phase.GOTO_START: _goto_start,
        Phase.READY: _ready,
        Phase.MISSION: _mission,
        Phase.CLEARING: _clearing,
        Phase.LANDING: _landing,
    }
