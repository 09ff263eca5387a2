"""One simulated vehicle: its parameters, commander and MAVLink links, over the fleet's arrays."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from firmware_sim.autopilot.commander import Commander
from firmware_sim.autopilot.estimator_errors import VelocityError
from firmware_sim.autopilot.fleet_control import ControllerGains
from firmware_sim.autopilot.params import ParamStore, wire_value
from firmware_sim.autopilot.requests import VehicleView
from firmware_sim.clock.sim_clock import SimClock
from firmware_sim.config import FleetConfig, VehicleConfig
from firmware_sim.geo import VehicleFrame, origin_offset_ned_m
from firmware_sim.mavlink import codec, inbound
from firmware_sim.mavlink.impairments import DOWN, UP, ImpairedQueue
from firmware_sim.mavlink.link import Address, UdpLink
from firmware_sim.mavlink.snapshot import VehicleSnapshot
from firmware_sim.mavlink.streams import GCS_RATES_HZ, ONBOARD_RATES_HZ, StreamSchedule
from firmware_sim.mavlink.telemetry import BUILDERS, WIRE_FIELDS, Fields
from firmware_sim.physics.state import FleetState, PhysicalParams
from flightmath.geodesy import GeoPoint
from flightmath.quaternion import euler_of
from mavframe.signing import Signing, SigningGate

log = logging.getLogger(__name__)
COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1
API_LINK, GCS_LINK = 0, 1


def boot_params(config: VehicleConfig, sysid: int) -> dict[str, float]:
    """The airframe's config as parameters, then the config's explicit overrides."""
    wind = config.wind_ned_m_s
    values = {
        "MAV_SYS_ID": sysid,
        "SIM_MASS": config.mass_kg,
        "SIM_DRAG": config.drag_n_s_m,
        "SIM_THR_HOVER": config.hover_thrust,
        "MPC_THR_HOVER": config.hover_thrust,
        "SIM_ATT_TAU": config.attitude_tau_s,
        "SIM_WIND_N": wind[0],
        "SIM_WIND_E": wind[1],
        "SIM_WIND_D": wind[2],
        "SIM_DIST_EN": int(config.paper_disturbance),
    }
    values.update(dict(config.params))
    return values


def quaternion_product(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """a ⊗ b of (w, x, y, z): flightmath.quaternion.multiply in scalar math, for one vehicle."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


class SimVehicle:
    def __init__(
        self,
        index: int,
        fleet: FleetConfig,
        state: FleetState,
        physical: PhysicalParams,
        gains: ControllerGains,
        clock: SimClock,
        on_lockstep_answer: Callable[[int, int], None],
        wake: Callable[[], None] = lambda: None,
        now_unix_s: Callable[[], float] = time.time,
    ):
        """`now_unix_s`: the wall clock that signing timestamps count from (the spec's clock)."""
        self.index = index
        self._now_unix_s = now_unix_s
        self.sysid = index + 1
        self.config = fleet.vehicles[index]
        self.site = fleet.home  # the world frame's origin
        self.clock = clock
        self._wake = wake  # tells the fleet that emission schedules may have moved
        self._state, self._physical, self._gains = state, physical, gains
        self._on_lockstep_answer = on_lockstep_answer
        self.params = ParamStore(boot_params(self.config, self.sysid), self._apply_param)
        self.commander = Commander(
            self.params, self.config.prearm_ok, self._notify, clock, self.config.prearm_delay_s
        )
        self.commander.set_home(self.config.spawn_ned_m)  # PX4 sets home at boot, again on arming
        spawn, offset = self.config.spawn_ned_m, origin_offset_ned_m(fleet, index)
        origin_ned = (spawn[0] + offset[0], spawn[1] + offset[1], spawn[2] + offset[2])
        self.frame = VehicleFrame.at(fleet.home, origin_ned, clock.now_us)
        self.velocity_error = VelocityError(fleet.seed, index, self.config.velocity_error_m_s)
        # the airframe's tilt error (physics/actuators.py), which its estimator does not see
        self.tilt_error: Callable[[int], tuple[float, float, float, float] | None] = lambda _i: None
        self.alive = True
        net, self._seed, self._lockstep = fleet.network, fleet.seed, fleet.clock.mode == "lockstep"
        self._signing_key = fleet.signing_key
        self.api_link = self._link(
            API_LINK,
            (net.bind_host, net.api_local_base_port + index),
            (net.host, net.api_remote_base_port + index),
        )
        self.links = [self.api_link]
        self._origin_sent: dict[int, tuple[GeoPoint, int]] = {}  # per link: what it last streamed
        streamable = set(BUILDERS)
        onboard = dict(ONBOARD_RATES_HZ)
        if self._lockstep:
            # The end-of-period requests replace PX4's 10 Hz ones (docs/lockstep.md).
            del onboard[mavlink.MAVLINK_MSG_ID_TIMESYNC]
        self._streams = {id(self.api_link): StreamSchedule(onboard, streamable)}
        if net.gcs_enabled:
            gcs = self._link(
                GCS_LINK, (net.bind_host, net.gcs_local_base_port + index), (net.host, net.gcs_remote_port)
            )
            self.links.append(gcs)
            self._streams[id(gcs)] = StreamSchedule(GCS_RATES_HZ, streamable)

    def _link(self, number: int, local: Address, remote: Address) -> UdpLink:
        """The API or the GCS link, impaired both ways as the vehicle's config says."""
        key = (self._seed, self.index, number)
        name = f"v{self.sysid}/{('api', 'gcs')[number]}"
        return UdpLink(
            name,
            local,
            remote,
            outbox=ImpairedQueue(self.config.impairment, (*key, DOWN)),
            inbox=ImpairedQueue(self.config.uplink_impairment, (*key, UP)),
            clock=self.clock,
            on_datagram=self._on_datagram,
            wake=self._wake,
            # Lockstep answers are the clock, not data: delaying them would stall the fleet.
            rx_exempt=codec.is_timesync if self._lockstep else None,
            signing=self._signing_gate(number, name),
        )

    def _signing_gate(self, number: int, name: str) -> SigningGate | None:
        if self._signing_key is None:
            return None
        # link id: the link's number (0 API, 1 GCS), as PX4 signs with its MAVLink channel's
        return SigningGate(Signing(self._signing_key, number, self._now_unix_s), name, log)

    @property
    def now_us(self) -> int:
        return self.clock.now_us

    # ---- parameters -> live arrays ----------------------------------------------------------
    def _apply_param(self, name: str, value: float) -> None:
        i, p, g = self.index, self._physical, self._gains
        rows: dict[str, tuple[np.ndarray, tuple[int, ...], float]] = {
            "SIM_MASS": (p.mass_kg, (i,), 1.0),
            "SIM_DRAG": (p.drag_n_s_m, (i,), 1.0),
            "SIM_THR_HOVER": (p.hover_thrust, (i,), 1.0),
            "SIM_ATT_TAU": (p.attitude_tau_s, (i,), 1.0),
            "SIM_WIND_N": (p.wind_ned_m_s, (i, 0), 1.0),
            "SIM_WIND_E": (p.wind_ned_m_s, (i, 1), 1.0),
            "SIM_WIND_D": (p.wind_ned_m_s, (i, 2), 1.0),
            "MC_ROLL_P": (p.att_p, (i, 0), 1.0),
            "MC_PITCH_P": (p.att_p, (i, 1), 1.0),
            "MC_YAW_P": (p.att_p, (i, 2), 1.0),
            "MC_ROLLRATE_MAX": (p.max_rate_rad_s, (i, 0), math.pi / 180),
            "MC_PITCHRATE_MAX": (p.max_rate_rad_s, (i, 1), math.pi / 180),
            "MC_YAWRATE_MAX": (p.max_rate_rad_s, (i, 2), math.pi / 180),
            "MPC_THR_HOVER": (g.hover_thrust, (i,), 1.0),
            "MPC_XY_CRUISE": (g.xy_cruise_m_s, (i,), 1.0),
            "MPC_TILTMAX_AIR": (g.tilt_max_rad, (i,), math.pi / 180),
        }
        if name == "SIM_DIST_EN":
            p.paper_disturbance[i] = value != 0
        elif name in rows:
            array, where, scale = rows[name]
            array[where] = value * scale

    def send_param(self, link: UdpLink, name: str) -> None:
        spec = self.params.spec(name)
        self.send(
            link,
            mavlink.MAVLink_param_value_message(
                param_id=name.encode(),
                param_value=wire_value(self.params[name], spec.param_type),
                param_type=spec.param_type,
                param_count=len(self.params),
                param_index=self.params.index_of(name),
            ),
        )

    # ---- state views ------------------------------------------------------------------------
    def view(self) -> VehicleView:
        s, i = self._state, self.index
        yaw = euler_of(tuple(s.q_body_to_ned[i].tolist()))[2]
        return VehicleView(
            tuple(s.pos_ned_m[i].tolist()), tuple(s.vel_ned_m_s[i].tolist()), yaw, bool(s.on_ground[i])
        )

    def snapshot(self) -> VehicleSnapshot:
        """What telemetry reports: positions in the vehicle's own EKF frame. The attitude stays
        as it is: the frames' rotation, ~1e-5 rad across a field, is below float32's noise."""
        s, i, c, to_local = self._state, self.index, self.commander, self.frame.to_local
        q = tuple(s.q_body_to_ned[i].tolist())
        tilt = self.tilt_error(i)
        if tilt is not None:  # what it reports is its estimate: the attitude without the error
            q = quaternion_product((tilt[0], -tilt[1], -tilt[2], -tilt[3]), q)
        home = c.home_ned_m
        vn, ve, vd = s.vel_ned_m_s[i].tolist()
        if not s.on_ground[i]:  # the estimator's error, in flight (at rest its velocity is right)
            en, ee, ed = self.velocity_error.at(self.now_us / 1e6)
            vn, ve, vd = vn + en, ve + ee, vd + ed
        return VehicleSnapshot(
            sysid=self.sysid,
            time_us=self.now_us,
            pos_ned_m=to_local.position(tuple(s.pos_ned_m[i].tolist())),
            vel_ned_m_s=to_local.vector((vn, ve, vd)),
            q_body_to_ned=q,
            rate_body_rad_s=tuple(s.rate_body_rad_s[i].tolist()),
            euler_rad=euler_of(q),
            armed=c.armed,
            mode=c.mode,
            landed_state=c.landed_state,
            prearm_ok=c.prearm_ok(self.now_us),
            origin=self.frame.origin,
            origin_set_us=self.frame.set_at_us,
            home_ned_m=None if home is None else to_local.position(home),
            thrust=c.last_thrust,
            hover_thrust=float(self._physical.hover_thrust[i]),
            battery_remaining=c.battery.remaining,
            battery_cell_v=c.battery.cell_voltage_v(self.params),
            battery_cells=int(self.params["BAT1_N_CELLS"]),
            battery_level=int(c.battery.level(self.params)),
            gps_glitch=bool(self.params["SIM_GPS_GLITCH"]),
            estimator_settled=c.estimator_settled(self.now_us),
        )

    def reset_origin(self, origin: GeoPoint) -> None:
        """A new EKF origin (SET_GPS_GLOBAL_ORIGIN, or a test): local positions jump, the
        vehicle stays where it is, GPS_GLOBAL_ORIGIN streams report the change."""
        self.frame = VehicleFrame.of_origin(self.site, origin, self.now_us)
        self._wake()

    # ---- MAVLink ----------------------------------------------------------------------------
    def streams_of(self, link: UdpLink) -> StreamSchedule:
        return self._streams[id(link)]

    def send(self, link: UdpLink, msg: mavlink.MAVLink_message, impaired: bool = True) -> None:
        frame = codec.encode(msg, sysid=self.sysid, compid=COMPID, seq=link.next_seq())
        self._send_frame(link, frame, impaired)

    def send_fields(self, link: UdpLink, msg_id: int, fields: Fields, impaired: bool = True) -> None:
        """send() of the message msg_id with these field values in wire order, without building
        a pymavlink message (codec.encode_fields: the same bytes)."""
        frame = codec.encode_fields(msg_id, fields, sysid=self.sysid, compid=COMPID, seq=link.next_seq())
        self._send_frame(link, frame, impaired)

    def _send_frame(self, link: UdpLink, frame: bytes, impaired: bool) -> None:
        if link.send(frame, self.now_us, impaired):
            self._wake()  # a delayed datagram may now be due before the fleet's next emission

    def emit_streams(self, now_us: int) -> None:
        """Take the received datagrams due by now_us, then send every stream message due and
        release the delayed outbound datagrams."""
        for link in self.links:
            link.deliver_due(now_us)
        snapshot = None
        for link in self.links:
            for msg_id in self._streams[id(link)].due(now_us):
                if snapshot is None:
                    snapshot = self.snapshot()
                if msg_id == mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN and not self._origin_news(link):
                    continue
                fields = WIRE_FIELDS.get(msg_id)
                if fields is None:
                    self.send(link, BUILDERS[msg_id](snapshot))
                else:
                    self.send_fields(link, msg_id, fields(snapshot))
            link.flush(now_us)

    def heartbeat_now(self) -> None:
        """An extra HEARTBEAT on every link: PX4 SIH shows a commanded mode change within
        ~0.1 s, not at its next 1 Hz one (a failsafe's, it shows at the next one)."""
        fields = WIRE_FIELDS[mavlink.MAVLINK_MSG_ID_HEARTBEAT](self.snapshot())
        for link in self.links:
            self.send_fields(link, mavlink.MAVLINK_MSG_ID_HEARTBEAT, fields)

    def _origin_news(self, link: UdpLink) -> bool:
        """PX4 streams GPS_GLOBAL_ORIGIN only when the origin changed since it last sent it."""
        key = (self.frame.origin, self.frame.set_at_us)
        if self._origin_sent.get(id(link)) == key:
            return False
        self._origin_sent[id(link)] = key
        return True

    @property
    def next_emission_us(self) -> int:
        """Earliest simulated time at which emit_streams has anything to do."""
        return min(
            min(self._streams[id(link)].next_due_us, link.outbox.next_release_us, link.inbox.next_release_us)
            for link in self.links
        )

    def request_lockstep(self, period_end_us: int) -> None:
        """The end-of-period TIMESYNC request of docs/lockstep.md; exempt from impairments."""
        self.send_fields(self.api_link, mavlink.MAVLINK_MSG_ID_TIMESYNC, (0, period_end_us * 1000), False)

    def on_timesync_response(self, ts1_ns: int) -> None:
        self._on_lockstep_answer(self.index, ts1_ns)

    def _on_datagram(self, link: UdpLink, data: bytes) -> None:
        self._wake()  # e.g. SET_MESSAGE_INTERVAL moves a stream
        decoded = codec.decode_datagram(data)
        link.counters.rx_bad_crc += decoded.bad_crc
        link.counters.rx_malformed += decoded.malformed
        for msg in decoded.messages:
            if not codec.is_for(msg, self.sysid, COMPID):
                link.counters.rx_other_target += 1
                continue
            link.counters.rx_messages += 1
            inbound.dispatch(self, link, msg)

    def _notify(self, severity: int, text: str) -> None:
        log.info("vehicle %d: %s", self.sysid, text)
        for link in self.links:
            self.send(link, mavlink.MAVLink_statustext_message(severity, text.encode()[:50]))

    # ---- lifecycle --------------------------------------------------------------------------
    async def open(self) -> None:
        for link in self.links:
            await link.open()

    def kill(self) -> None:
        """Simulated power loss: links go deaf and mute, motors stop."""
        self.alive = False
        for link in self.links:
            link.alive = False
        self.commander.terminate()

    def close(self) -> None:
        for link in self.links:
            link.close()
