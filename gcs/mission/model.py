"""The mission as frozen typed values. Vectors are in the paper frame (ENU, z up) unless named."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

Vec3 = tuple[float, float, float]
LeaderLaw = Literal["finite-time", "pd"]
FollowerMode = Literal["leader", "consensus"]


@dataclass(frozen=True)
class VehicleParams:
    mass_kg: float
    drag_n_s_m: float  # K of (2.1)
    gravity_m_s2: float
    hover_thrust: float  # PX4 MPC_THR_HOVER
    max_tilt_deg: float
    thrust_min: float
    thrust_max: float

    @property
    def drag_per_mass_1_s(self) -> float:
        return self.drag_n_s_m / self.mass_kg


@dataclass(frozen=True)
class CosineTerm:
    axis: int  # 0 x, 1 y, 2 z
    amplitude_m: float
    omega_rad_s: float
    phase_rad: float


@dataclass(frozen=True)
class Reference:
    """p_d(t) = offset + rate t + Σ amplitude cos(omega t + phase), per axis."""

    offset_m: Vec3
    rate_m_s: Vec3
    cosines: tuple[CosineTerm, ...]


@dataclass(frozen=True)
class ExogenousLeader:
    name: str
    initial_position_m: Vec3
    tracker_kp_1_s2: float
    tracker_kd_1_s: float


@dataclass(frozen=True)
class LeaderGains:
    k1: float
    k2: float
    alpha1: float
    alpha2: float

    def as_pd(self) -> LeaderGains:
        """Remark 3.1: the same law with α1 = α2 = 1 is the PD baseline."""
        return LeaderGains(self.k1, self.k2, 1.0, 1.0)


@dataclass(frozen=True)
class LeaderSpec:
    name: str
    offset_m: Vec3  # Δ_i
    initial_position_m: Vec3
    b: float  # weight of the link from l0 (0 when it does not hear l0)


@dataclass(frozen=True)
class Edge:
    a: str
    b: str
    weight: float


@dataclass(frozen=True)
class FollowerGains:
    mode: FollowerMode
    upsilon: float  # Υ, input saturation per axis
    zeta: float  # ζ of the Riccati equation
    iota: float  # ι of the Riccati equation
    vartheta: float  # ϑ_f, leakage of α_f
    gamma: float  # Γ_f = γ I
    chi: float  # χ_f
    theta: float  # θ_f
    varrho: float  # ϱ_f
    alpha0_diag: float
    alpha0_offdiag: float
    beta0: float


@dataclass(frozen=True)
class FollowerSpec:
    name: str
    d: float  # d_fl, weight of the link from the cluster leader
    slot_offset_m: Vec3  # start position relative to the leader


@dataclass(frozen=True)
class Cluster:
    leader: str
    followers: tuple[FollowerSpec, ...]
    edges: tuple[Edge, ...]


@dataclass(frozen=True)
class Disturbance:
    """d(t) = amplitude ⊙ sin(omega t + phase), paper frame, added to every vehicle's accel."""

    enabled: bool
    amplitude_m_s2: Vec3
    omega_rad_s: Vec3
    phase_rad: Vec3


@dataclass(frozen=True)
class Objectives:
    settle_threshold_m: float
    settle_within_s: float
    steady_error_max_m: float
    follower_velocity_error_max_m_s: float
    min_separation_m: float


@dataclass(frozen=True)
class Prediction:
    """The actuation delay the agents predict over (gcs.control.prediction), per axis kind."""

    enabled: bool = True
    horizontal_s: float = 0.12
    vertical_s: float = 0.05
    # Carry each sample from when it was measured (its age through the link's clock sync), not
    # from now; ages above the cap are taken as the cap (a link that late is not predicted over).
    # Off by default: on PX4 SIH over loopback the horizon above (measured there without it)
    # already covers a sample's usual age, and with it the triangle settled later (docs/links.md).
    # On for a slow link.
    latency: bool = False
    max_sample_age_s: float = 0.3

    @property
    def horizon_paper_s(self) -> tuple[float, float, float]:
        """Per paper-frame axis: x east, y north horizontal, z up vertical."""
        return (self.horizontal_s, self.horizontal_s, self.vertical_s)


@dataclass(frozen=True)
class LinkConfig:
    """When a vehicle's link counts as lost or degraded (gcs.flight.link_watch)."""

    lost_after_s: float = 3.0  # no frame of any kind this long: lost (QGroundControl: 3.5 s)
    degraded_below: float = 0.7  # fraction of its frames received over the window
    quality_window_s: float = 2.0
    # A command and its ACK both cross the link: at 20 % loss each way a third of the tries fail,
    # so a command is sent up to this many times before the vehicle counts as refusing it.
    command_tries: int = 10
    command_timeout_s: float = 0.5
    # MAVLink 2 signing on every vehicle link (mavframe.signing) unless --signing-key says
    # otherwise: the key file, resolved from the mission file's folder
    signing_key_file: Path | None = None


@dataclass(frozen=True)
class SafetyConfig:
    """The separation guard (gcs.control.separation): what the flight keeps between aircraft."""

    separation_guard: bool = True
    min_separation_m: float = 0.5  # centre to centre; also the flight's separation objective
    # The barrier sits this much further out: the commands act an actuation delay late and are
    # held for a period, so the guard aims outside the distance it must keep.
    margin_m: float = 0.05
    brake_m_s2: float = 2.0  # what each aircraft of a pair may spend braking (α)
    gamma_1_s: float = 2.0  # how fast a pair may approach its barrier (ḣ ≥ −γ h)
    range_m: float = 5.0  # aircraft further apart do not constrain each other
    # τ of the transit guard's rows (gcs.control.transit_guard): how late the autopilot's
    # velocity answers a velocity setpoint, as a first-order lag; PX4 SIH's measured default
    # (docs/px4-conformance.md: 90 % in 0.9-1.3 s). Another autopilot or tuning: measure it there.
    transit_response_s: float = 0.5
    # An aircraft reporting less charge than this (SYS_STATUS) lands, with whoever steers by it;
    # the formation goes on without it. 0: off (the autopilot's own failsafe only).
    land_below_battery: float = 0.25
    # The pre-flight gate (gcs.flight.preflight_gate): nobody arms unless every aircraft reports
    # at least this charge, and all its other checks pass.
    arm_above_battery: float = 0.5
    preflight_timeout_s: float = 45.0  # checks still failing this long after all are configured
    # An aircraft whose newest position is older than this (our clock) is not flown on it: it
    # brakes on its autopilot's own estimate and the reference holds (gcs.flight.stale_watch).
    # 0: off. Ten times the 95th percentile of sample ages on a loaded machine (46-50 ms).
    stale_telemetry_s: float = 0.5

    @property
    def barrier_m(self) -> float:
        return self.min_separation_m + self.margin_m


@dataclass(frozen=True)
class GeofenceConfig:
    """The mission's fence (gcs.control.geofence, gcs.flight.fence_watch); heights above the site."""

    enabled: bool = False
    floor_m: float = 2.0
    ceiling_m: float = 40.0
    radius_m: float = 30.0  # around the site, horizontally
    margin_m: float = 1.0  # predicted breaches are bent inward from this far inside
    bend: bool = True  # False: no bending, only the breach action (to test it)
    breach_action: str = "land"  # "land": the aircraft (and who steers by it); "land_all"


@dataclass(frozen=True)
class DisturbanceObserverConfig:
    """Compensation of the acceleration the vehicle model leaves unexplained (gcs.control.disturbance)."""

    enabled: bool = True
    tau_s: float = 1.0  # slow: the laws' own transients must not be taken for a disturbance
    limit_m_s2: float = 1.5  # per axis; a real trim error is a few tenths


@dataclass(frozen=True)
class TelemetryConfig:
    """How the ground station reads its vehicles (gcs.vehicle)."""

    velocity_bias_tau_s: float = 0.05  # 0: the autopilot's velocity as it is


@dataclass(frozen=True)
class Site:
    """The common frame's reference point on the ground (WGS84 degrees, metres AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True)
class Mission:
    name: str
    source: str
    duration_s: float
    control_rate_hz: float
    sim_dt_s: float
    formation_origin_alt_m: float
    yaw_ned_rad: float
    vehicle: VehicleParams
    reference: Reference
    exogenous: ExogenousLeader
    leader_law: LeaderLaw
    leader_gains: LeaderGains
    leaders: tuple[LeaderSpec, ...]
    leader_edges: tuple[Edge, ...]
    follower_gains: FollowerGains
    clusters: tuple[Cluster, ...]
    disturbance: Disturbance
    objectives: Objectives
    site: Site | None = None  # None: the EKF origin of the first aircraft (gcs.vehicle.frames)
    prediction: Prediction = Prediction()
    telemetry: TelemetryConfig = TelemetryConfig()
    link: LinkConfig = LinkConfig()
    disturbance_observer: DisturbanceObserverConfig = DisturbanceObserverConfig()
    safety: SafetyConfig = SafetyConfig()
    geofence: GeofenceConfig = GeofenceConfig()
    # [objectives.<autopilot>]: what an autopilot is honestly held to where it differs
    autopilot_objectives: tuple[tuple[str, Objectives], ...] = ()

    def objectives_for(self, autopilot: str) -> Objectives:
        """`autopilot`'s objectives: "mock", "ideal-mock" (`--ideal-mock`), "px4-sih" or
        "connect" (vehicles run elsewhere)."""
        return dict(self.autopilot_objectives).get(autopilot, self.objectives)

    @property
    def followers(self) -> tuple[FollowerSpec, ...]:
        return tuple(f for c in self.clusters for f in c.followers)

    @property
    def agent_names(self) -> tuple[str, ...]:
        """Every aircraft in fleet order: l0, the leaders, then followers cluster by cluster.

        Vehicle i of the fleet (MAVLink sysid i + 1) flies agent_names[i].
        """
        return (self.exogenous.name, *(l.name for l in self.leaders), *(f.name for f in self.followers))

    def gains_for(self, law: str) -> LeaderGains:
        """The leader gains a law flies with: PD is (3.3) with α1 = α2 = 1 (Remark 3.1)."""
        return self.leader_gains if law == "finite-time" else self.leader_gains.as_pd()

    def leader_of(self, follower: str) -> str:
        for cluster in self.clusters:
            if any(f.name == follower for f in cluster.followers):
                return cluster.leader
        raise KeyError(follower)
