"""Read a mission TOML file into a `Mission`, validating names and graph references."""

from __future__ import annotations

import tomllib
from pathlib import Path

from gcs.mission.model import (
    Cluster,
    CosineTerm,
    Disturbance,
    DisturbanceObserverConfig,
    Edge,
    ExogenousLeader,
    FollowerGains,
    FollowerSpec,
    GeofenceConfig,
    LeaderGains,
    LeaderSpec,
    LinkConfig,
    Mission,
    Objectives,
    Prediction,
    Reference,
    SafetyConfig,
    Site,
    TelemetryConfig,
    VehicleParams,
)
from gcs.mission.toml_table import MissionConfigError, Table

MISSIONS_DIR = Path(__file__).resolve().parents[2] / "configs" / "missions"
_AXES = {"x": 0, "y": 1, "z": 2}


def resolve_mission_path(name_or_path: str) -> Path:
    """A mission name from configs/missions/ (without .toml), or a path to a TOML file."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        if not candidate.is_file():
            raise MissionConfigError(f"{candidate}: no such mission file")
        return candidate
    named = MISSIONS_DIR / f"{name_or_path}.toml"
    if named.is_file():
        return named
    known = ", ".join(sorted(p.stem for p in MISSIONS_DIR.glob("*.toml"))) or "none"
    raise MissionConfigError(f"unknown mission '{name_or_path}' (known: {known}; or give a path)")


def load_mission(name_or_path: str) -> Mission:
    path = resolve_mission_path(name_or_path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise MissionConfigError(f"{path}: not valid TOML: {exc}") from exc
    root = Table(raw, "", path)
    mission = _mission(root, path)
    root.finish()
    _check_names(mission, root)
    _check_graphs(mission)
    return mission


def _mission(root: Table, path: Path) -> Mission:
    top = root.table("mission")
    objectives, autopilot_objectives = _objectives(root.table("objectives"))
    leaders = root.table("leaders")
    mission = Mission(
        name=top.string("name"),
        source=str(path),
        duration_s=top.number("duration_s", positive=True),
        control_rate_hz=top.number("control_rate_hz", 50.0, positive=True),
        sim_dt_s=top.number("sim_dt_s", 0.001, positive=True),
        formation_origin_alt_m=top.number("formation_origin_alt_m", positive=True),
        yaw_ned_rad=top.number("yaw_ned_rad", 0.0),
        vehicle=_finished(_vehicle, root.table("vehicle")),
        reference=_finished(_reference, root.table("reference")),
        exogenous=_finished(_exogenous, root.table("exogenous_leader")),
        leader_law=leaders.string("law", "finite-time", ("finite-time", "pd")),  # type: ignore[arg-type]
        leader_gains=_leader_gains(leaders),
        leaders=tuple(_finished(_leader, t) for t in leaders.tables("agents")),
        leader_edges=_edges(leaders, "edges"),
        follower_gains=_finished(_follower_gains, root.table("followers")),
        clusters=tuple(_finished(_cluster, t) for t in root.tables("clusters")),
        disturbance=_finished(_disturbance, root.table("disturbance")),
        objectives=objectives,
        site=_finished(_site, root.table("site")) if root.has("site") else None,
        prediction=_finished(_prediction, root.table("prediction", {})),
        telemetry=_finished(_telemetry, root.table("telemetry", {})),
        link=_finished(_link, root.table("link", {})),
        disturbance_observer=_finished(_disturbance_observer, root.table("disturbance_observer", {})),
        safety=_finished(_safety, root.table("safety", {})),
        geofence=_finished(_geofence, root.table("geofence", {})),
        autopilot_objectives=autopilot_objectives,
    )
    top.finish()
    leaders.finish()
    return mission


def _finished(parse, table: Table):  # type: ignore[no-untyped-def]
    value = parse(table)
    table.finish()
    return value


def _vehicle(t: Table) -> VehicleParams:
    hover = t.number("hover_thrust", 0.5, positive=True)
    if hover >= 1:
        raise t.error("hover_thrust", "a fraction in (0, 1)", hover)
    return VehicleParams(
        mass_kg=t.number("mass_kg", positive=True),
        drag_n_s_m=t.number("drag_n_s_m"),
        gravity_m_s2=t.number("gravity_m_s2", 9.81, positive=True),
        hover_thrust=hover,
        max_tilt_deg=t.number("max_tilt_deg", 35.0, positive=True),
        thrust_min=t.number("thrust_min", 0.05),
        thrust_max=t.number("thrust_max", 0.95, positive=True),
    )


def _reference(t: Table) -> Reference:
    terms = []
    for term in t.tables("cosines"):
        terms.append(
            CosineTerm(
                axis=_AXES[term.string("axis", choices=tuple(_AXES))],
                amplitude_m=term.number("amplitude_m"),
                omega_rad_s=term.number("omega_rad_s"),
                phase_rad=term.number("phase_rad", 0.0),
            )
        )
        term.finish()
    return Reference(
        offset_m=t.vec3("offset_m", [0.0, 0.0, 0.0]),
        rate_m_s=t.vec3("rate_m_s", [0.0, 0.0, 0.0]),
        cosines=tuple(terms),
    )


def _exogenous(t: Table) -> ExogenousLeader:
    return ExogenousLeader(
        name=t.string("name", "l0"),
        initial_position_m=t.vec3("initial_position_m"),
        tracker_kp_1_s2=t.number("tracker_kp_1_s2", positive=True),
        tracker_kd_1_s=t.number("tracker_kd_1_s", positive=True),
    )


def _leader_gains(t: Table) -> LeaderGains:
    alpha1 = t.number("alpha1", positive=True)
    if alpha1 >= 1:
        raise t.error("alpha1", "0 < alpha1 < 1 (Theorem 3.1)", alpha1)
    # Theorem 3.1 ties α2 to α1; an explicit value overrides it for experiments.
    alpha2 = t.number("alpha2", 2 * alpha1 / (1 + alpha1), positive=True)
    return LeaderGains(
        k1=t.number("k1", positive=True), k2=t.number("k2", positive=True), alpha1=alpha1, alpha2=alpha2
    )


def _leader(t: Table) -> LeaderSpec:
    return LeaderSpec(
        name=t.string("name"),
        offset_m=t.vec3("offset_m"),
        initial_position_m=t.vec3("initial_position_m"),
        b=t.number("b", 0.0),
    )


def _edges(t: Table, key: str) -> tuple[Edge, ...]:
    return tuple(Edge(a, b, 1.0) for a, b in t.pairs(key, []))


def _follower_gains(t: Table) -> FollowerGains:
    return FollowerGains(
        mode=t.string("mode", "leader", ("leader", "consensus")),  # type: ignore[arg-type]
        upsilon=t.number("upsilon", positive=True),
        zeta=t.number("zeta", positive=True),
        iota=t.number("iota", positive=True),
        vartheta=t.number("vartheta", positive=True),
        gamma=t.number("gamma", positive=True),
        chi=t.number("chi"),
        theta=t.number("theta"),
        varrho=t.number("varrho"),
        alpha0_diag=t.number("alpha0_diag"),
        alpha0_offdiag=t.number("alpha0_offdiag"),
        beta0=t.number("beta0"),
    )


def _cluster(t: Table) -> Cluster:
    followers = []
    for f in t.tables("followers"):
        followers.append(
            FollowerSpec(name=f.string("name"), d=f.number("d", 0.0), slot_offset_m=f.vec3("slot_offset_m"))
        )
        f.finish()
    return Cluster(leader=t.string("leader"), followers=tuple(followers), edges=_edges(t, "edges"))


def _disturbance(t: Table) -> Disturbance:
    return Disturbance(
        enabled=t.boolean("enabled", False),
        amplitude_m_s2=t.vec3("amplitude_m_s2", [0.0, 0.0, 0.0]),
        omega_rad_s=t.vec3("omega_rad_s", [0.0, 0.0, 0.0]),
        phase_rad=t.vec3("phase_rad", [0.0, 0.0, 0.0]),
    )


def _prediction(t: Table) -> Prediction:
    default = Prediction()
    p = Prediction(
        enabled=t.boolean("enabled", default.enabled),
        horizontal_s=t.number("horizontal_s", default.horizontal_s),
        vertical_s=t.number("vertical_s", default.vertical_s),
        latency=t.boolean("latency", default.latency),
        max_sample_age_s=t.number("max_sample_age_s", default.max_sample_age_s),
    )
    for key in ("horizontal_s", "vertical_s", "max_sample_age_s"):
        if not 0.0 <= getattr(p, key) <= 1.0:
            raise t.error(key, "a delay of 0 to 1 s", getattr(p, key))
    return p


def _disturbance_observer(t: Table) -> DisturbanceObserverConfig:
    d = DisturbanceObserverConfig()
    return DisturbanceObserverConfig(
        enabled=t.boolean("enabled", d.enabled),
        tau_s=t.number("tau_s", d.tau_s, positive=True),
        limit_m_s2=t.number("limit_m_s2", d.limit_m_s2, positive=True),
    )


def _safety(t: Table) -> SafetyConfig:
    d = SafetyConfig()
    safety = SafetyConfig(
        separation_guard=t.boolean("separation_guard", d.separation_guard),
        min_separation_m=t.number("min_separation_m", d.min_separation_m, positive=True),
        margin_m=_at_least_zero(t, "margin_m", d.margin_m),
        brake_m_s2=t.number("brake_m_s2", d.brake_m_s2, positive=True),
        gamma_1_s=t.number("gamma_1_s", d.gamma_1_s, positive=True),
        range_m=t.number("range_m", d.range_m, positive=True),
        transit_response_s=t.number("transit_response_s", d.transit_response_s),
        land_below_battery=_fraction(t, "land_below_battery", d.land_below_battery),
        arm_above_battery=_fraction(t, "arm_above_battery", d.arm_above_battery),
        preflight_timeout_s=t.number("preflight_timeout_s", d.preflight_timeout_s, positive=True),
        stale_telemetry_s=t.number("stale_telemetry_s", d.stale_telemetry_s),
    )
    if safety.stale_telemetry_s < 0:  # `number` has already refused what is not finite
        raise t.error("stale_telemetry_s", "a time in seconds >= 0 (0: off)", safety.stale_telemetry_s)
    if safety.transit_response_s < 0:
        lag = "a time in seconds >= 0 (0: the autopilot flies a velocity setpoint at once)"
        raise t.error("transit_response_s", lag, safety.transit_response_s)
    return safety


def _geofence(t: Table) -> GeofenceConfig:
    d = GeofenceConfig()
    fence = GeofenceConfig(
        enabled=t.boolean("enabled", d.enabled),
        floor_m=t.number("floor_m", d.floor_m),
        ceiling_m=t.number("ceiling_m", d.ceiling_m, positive=True),
        radius_m=t.number("radius_m", d.radius_m, positive=True),
        margin_m=_at_least_zero(t, "margin_m", d.margin_m),
        bend=t.boolean("bend", d.bend),
        breach_action=t.string("breach_action", d.breach_action, ("land", "land_all")),
    )
    lowest = fence.floor_m + 2 * fence.margin_m
    if fence.ceiling_m <= lowest:
        raise t.error("ceiling_m", f"a height above floor_m + 2 margin_m ({lowest:g})", fence.ceiling_m)
    return fence


def _fraction(t: Table, key: str, default: float) -> float:
    value = t.number(key, default)
    if not 0.0 <= value < 1.0:
        raise t.error(key, "a fraction in [0, 1)", value)
    return value


def _at_least_zero(t: Table, key: str, default: float) -> float:
    value = t.number(key, default)
    if value < 0:
        raise t.error(key, "a distance in metres >= 0", value)
    return value


def _telemetry(t: Table) -> TelemetryConfig:
    tau = t.number("velocity_bias_tau_s", TelemetryConfig().velocity_bias_tau_s)
    if tau < 0:
        raise t.error("velocity_bias_tau_s", "0 (off) or a time constant in seconds", tau)
    return TelemetryConfig(velocity_bias_tau_s=tau)


def _link(t: Table) -> LinkConfig:
    d = LinkConfig()
    link = LinkConfig(
        lost_after_s=t.number("lost_after_s", d.lost_after_s),
        degraded_below=t.number("degraded_below", d.degraded_below),
        quality_window_s=t.number("quality_window_s", d.quality_window_s),
        command_tries=t.integer("command_tries", d.command_tries),
        command_timeout_s=t.number("command_timeout_s", d.command_timeout_s),
        signing_key_file=t.path_or_none("signing_key_file"),
    )
    if link.command_tries < 1:
        raise t.error("command_tries", "a number of tries >= 1", link.command_tries)
    if not link.command_timeout_s > 0:
        raise t.error("command_timeout_s", "a time in seconds > 0", link.command_timeout_s)
    if not link.lost_after_s > 0:
        raise t.error("lost_after_s", "a time in seconds > 0", link.lost_after_s)
    if not 0.0 <= link.degraded_below <= 1.0:
        raise t.error("degraded_below", "a fraction of frames received, 0 to 1", link.degraded_below)
    if not link.quality_window_s > 0:
        raise t.error("quality_window_s", "a time in seconds > 0", link.quality_window_s)
    return link


def _site(t: Table) -> Site:
    lat, lon = t.number("lat_deg"), t.number("lon_deg")
    if not -90.0 < lat < 90.0:
        raise t.error("lat_deg", "a latitude in (-90, 90) degrees", lat)
    if not -180.0 <= lon <= 180.0:
        raise t.error("lon_deg", "a longitude in [-180, 180] degrees", lon)
    return Site(lat_deg=lat, lon_deg=lon, alt_m=t.number("alt_m"))


AUTOPILOT_KEYS = ("mock", "ideal-mock", "px4-sih", "connect")


def _objectives(t: Table) -> tuple[Objectives, tuple[tuple[str, Objectives], ...]]:
    """[objectives], and each [objectives.<autopilot>] over it (keys it leaves out: the base's)."""
    base = _objectives_of(t)
    per_autopilot = []
    for key in AUTOPILOT_KEYS:
        if t.has(key):
            sub = t.table(key)
            fields = Objectives.__dataclass_fields__
            per_autopilot.append(
                (key, Objectives(**{k: sub.number(k, getattr(base, k), positive=True) for k in fields}))
            )
            sub.finish()
    t.finish()
    return base, tuple(per_autopilot)


def _objectives_of(t: Table) -> Objectives:
    return Objectives(
        settle_threshold_m=t.number("settle_threshold_m", positive=True),
        settle_within_s=t.number("settle_within_s", positive=True),
        steady_error_max_m=t.number("steady_error_max_m", positive=True),
        follower_velocity_error_max_m_s=t.number("follower_velocity_error_max_m_s", positive=True),
        min_separation_m=t.number("min_separation_m", positive=True),
    )


def _check_graphs(mission: Mission) -> None:
    """Assumption 2.1 when the file is read, so a disconnected graph is a mission error that
    names the file rather than a failure deep inside a simulation or a flight."""
    # Imported here: gcs.control.hierarchy imports gcs.mission.model, whose package imports us.
    from gcs.control.graph import GraphError
    from gcs.control.hierarchy import build_hierarchy

    try:
        build_hierarchy(mission)
    except GraphError as exc:
        raise MissionConfigError(f"{mission.source}: {exc}") from exc


def _check_names(mission: Mission, root: Table) -> None:
    """Graph references must name agents that exist, and names must be unique."""
    names = mission.agent_names
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise MissionConfigError(f"{mission.source}: agent names used twice: {', '.join(duplicates)}")
    leaders = {l.name for l in mission.leaders}
    for edge in mission.leader_edges:
        for end in (edge.a, edge.b):
            if end not in leaders:
                raise root.error("leaders.edges", f"leader names ({', '.join(sorted(leaders))})", end)
    for index, cluster in enumerate(mission.clusters):
        if cluster.leader not in leaders:
            raise root.error(f"clusters[{index}].leader", "the name of a leader", cluster.leader)
        members = {f.name for f in cluster.followers}
        for edge in cluster.edges:
            for end in (edge.a, edge.b):
                if end not in members:
                    raise root.error(f"clusters[{index}].edges", "names of this cluster's followers", end)
