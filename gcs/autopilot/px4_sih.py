"""Real PX4: one PX4 SITL process with its built-in SIH quadrotor per aircraft.

Each instance gets its own work folder (parameters, dataman, `px4.log`, kept beside the flight's
recording), its own home at the aircraft's spawn point (SIH_LOC_* through PX4_HOME_LAT/LON/ALT,
so every EKF origin differs as on a real field), the mission's airframe, and the flight's own
ports: PX4's start-up script sources `px4-rc.mavlink` from PATH before its own, so the launcher
writes one that starts the API link from `fleet_base_port + i` to `api_base_port + i` (PX4's
stock script sends every instance above 9 to 14549) and, if asked, the QGroundControl link.
Instance numbers (PX4's machine-wide /tmp/px4-sock-<i>, /tmp/px4_lock-<i>) are claimed with a
lock of our own so parallel flights never share one. Everything started is stopped by PID.
"""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import logging
import os
import signal
import subprocess
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from flightmath.geodesy import GeoPoint, MapProjection
from gcs.autopilot.sih_truth import MOCAP_PARAMS, SihTruthLinks
from gcs.flight.plan import AircraftPlan
from gcs.mission.model import VehicleParams

log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_DIRS = (REPO_ROOT.parent / "shared" / "px4-sih",)
BUILD_HINT = "build it with tools/px4-sih/README.md, then pass --px4-sih-dir DIR or set PX4_SIH_DIR"
STARTED_LINE = "Startup script returned successfully"
# PX4 SIH's default quadrotor (SIH_* defaults): the mission's airframe is scaled from it.
SIH_T_MAX_N, SIH_IXX, SIH_IZZ, SIH_Q_MAX_NM, SIH_KDW = 5.0, 0.025, 0.03, 0.1, 0.025
CLAIM_DIR = Path("/tmp")
# Where the EKF's position comes from: SIH's simulated GPS and barometer (PX4's default), or a
# motion-capture system made of SIH's ground truth (gcs.autopilot.sih_truth).
Positioning = Literal["gps", "mocap"]
MAX_INSTANCE = 240  # PX4's ports of instance i are 14580 + i and up: keep them below 15000


class Px4SihError(RuntimeError):
    """PX4 SIH missing, or an instance that would not start (the message says which and why)."""


def find_px4_sih(explicit: Path | None = None) -> Path:
    """--px4-sih-dir, else $PX4_SIH_DIR, else ../shared/px4-sih beside the repository."""
    env = os.environ.get("PX4_SIH_DIR")
    candidates = [explicit] if explicit else [Path(env)] if env else list(DEFAULT_DIRS)
    for folder in candidates:
        if folder is not None and (folder / "bin" / "px4").is_file() and (folder / "etc").is_dir():
            return folder.resolve()
    where = explicit or env or " or ".join(str(d) for d in DEFAULT_DIRS)
    raise Px4SihError(f"no PX4 SIH build (bin/px4 and etc/) at {where}: {BUILD_HINT}")


def airframe_params(vehicle: VehicleParams) -> dict[str, float]:
    """SIH parameters that make PX4's simulated quadrotor the mission's: its mass and linear
    drag, and motors whose hover thrust is the mission's. Inertia, yaw torque and rotational
    drag scale with the motors' thrust, so PX4's default attitude tuning fits as it does SIH's
    own quadrotor (the same angular acceleration per unit of command)."""
    t_max = vehicle.mass_kg * vehicle.gravity_m_s2 / (4.0 * vehicle.hover_thrust)
    scale = t_max / SIH_T_MAX_N
    return {
        "SIH_MASS": vehicle.mass_kg,
        "SIH_KDV": vehicle.drag_n_s_m,
        "SIH_T_MAX": t_max,
        "SIH_IXX": SIH_IXX * scale,
        "SIH_IYY": SIH_IXX * scale,
        "SIH_IZZ": SIH_IZZ * scale,
        "SIH_Q_MAX": SIH_Q_MAX_NM * scale,
        "SIH_KDW": SIH_KDW * scale,
        "MPC_THR_HOVER": vehicle.hover_thrust,
    }


def mavlink_script(
    api_local: int, api_remote: int, gcs_local: int | None, truth: tuple[int, int] | None = None
) -> str:
    """Our `px4-rc.mavlink`: the API (onboard) link on the flight's ports, nothing else PX4's
    stock script starts (payload, gimbal links), the QGC link if asked, and SIH's ground truth
    (HIL_STATE_QUATERNION at 50 Hz; its estimate at 10 Hz and EKF origin at 1 Hz) from
    `truth` = (local, remote) if asked."""
    lines = [
        "#!/bin/sh",
        "# Written by gcs/autopilot/px4_sih.py; sourced by PX4's rcS in place of its own.",
        f"mavlink start -x -u {api_local} -r 4000000 -f -m onboard -o {api_remote}",
    ]
    if gcs_local is not None:
        lines.append(f"mavlink start -x -u {gcs_local} -r 4000000 -f")  # sends to 14550
    if truth is not None:
        local, remote = truth
        lines.append(f"mavlink start -x -u {local} -r 400000 -m custom -o {remote}")
        lines.append(f"mavlink stream -r 50 -s HIL_STATE_QUATERNION -u {local}")
        # sih_truth's mocap sets the origin once the EKF follows its samples, and waits for it
        lines.append(f"mavlink stream -r 10 -s LOCAL_POSITION_NED -u {local}")
        lines.append(f"mavlink stream -r 1 -s GPS_GLOBAL_ORIGIN -u {local}")
    return "\n".join(lines) + "\n"


def _mocap_env() -> dict[str, str]:
    return {f"PX4_PARAM_{k}": str(v) for k, v in MOCAP_PARAMS.items()}


class InstanceClaims:
    """PX4 instance numbers held for this flight: our own lock per number (parallel flights
    of ours), and PX4's lock free (anyone else's PX4)."""

    def __init__(self) -> None:
        self._held: dict[int, int] = {}

    def claim(self, count: int, start: int = 0) -> list[int]:
        for i in range(start, MAX_INSTANCE):
            if len(self._held) == count:
                break
            fd = os.open(CLAIM_DIR / f"gcs-px4-claim-{i}", os.O_CREAT | os.O_RDWR, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            if _px4_running(i):
                fcntl.flock(fd, fcntl.LOCK_UN)
                os.close(fd)
                continue
            self._held[i] = fd
        if len(self._held) < count:
            self.release()
            raise Px4SihError(f"fewer than {count} free PX4 instance numbers below {MAX_INSTANCE}")
        return sorted(self._held)

    def release(self) -> None:
        for fd in self._held.values():
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_UN)
                os.close(fd)
        self._held.clear()


def _px4_running(instance: int) -> bool:
    path = Path(f"/tmp/px4_lock-{instance}")
    if not path.exists():
        return False
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return True  # someone else's, not ours to open: treat as taken
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)


@dataclass
class Instance:
    name: str
    number: int
    sysid: int
    work_dir: Path
    process: subprocess.Popen[bytes]

    @property
    def log_path(self) -> Path:
        return self.work_dir / "px4.log"

    def log_tail(self, lines: int = 8) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return "(no px4.log)"
        return "\n".join(text[-lines:])


class Px4SihFleet:
    """One PX4 SIH process per aircraft. `async with` starts them (each at its spawn point, on
    the flight's ports) and waits for their start-up scripts; leaving stops every one by PID."""

    lockstep_capable = False  # PX4 SIH paces itself to the wall clock

    def __init__(
        self, px4_dir: Path, plan: Sequence[AircraftPlan], world: GeoPoint, vehicle: VehicleParams,
        work_dir: Path, api_base_port: int, fleet_base_port: int, qgc_link: bool,
        gcs_base_port: int = 18570, start_timeout_s: float = 30.0,
        truth_ports: tuple[int, int] | None = None, positioning: Positioning = "gps",
        params: Mapping[str, Mapping[str, float]] | None = None,
    ) -> None:  # fmt: skip
        self.px4_dir, self.plan, self.world, self.vehicle = px4_dir, tuple(plan), world, vehicle
        # absolute: PX4 is started in its folder and also told it (-w), so a relative path
        # ("logs/…", `gcs fly`'s default) would be taken from inside itself and not exist
        self.work_dir = Path(work_dir).resolve()
        self.api_base_port, self.fleet_base_port = api_base_port, fleet_base_port
        self.qgc_link, self.gcs_base_port, self.start_timeout_s = qgc_link, gcs_base_port, start_timeout_s
        self.truth_ports = truth_ports  # (PX4's base, ours): SIH ground truth of instance i on + i
        if positioning == "mocap" and truth_ports is None:
            raise ValueError("mocap positioning is made of SIH's ground truth: it needs truth_ports")
        self.positioning = positioning  # "gps": SIH's GPS and baro; "mocap": gcs.autopilot.sih_truth
        self.truth: SihTruthLinks | None = None
        self.urls = tuple(f"udpin://127.0.0.1:{api_base_port + i}" for i in range(len(plan)))
        self.params = {} if params is None else params  # per aircraft, set at boot (PX4_PARAM_<NAME>)
        unknown = sorted(set(self.params) - {p.name for p in self.plan})
        if unknown:
            raise ValueError(f"PX4 parameters for aircraft not in the mission: {', '.join(unknown)}")
        self.instances: list[Instance] = []
        self._claims = InstanceClaims()

    async def __aenter__(self) -> Px4SihFleet:
        try:
            if self.truth_ports is not None:  # listening before PX4 starts: no sample is lost
                mocap = self.world if self.positioning == "mocap" else None
                self.truth = await SihTruthLinks(self.truth_listen_ports(), mocap).open()
            numbers = self._claims.claim(len(self.plan))
            bin_dir = self._command_links()
            for i, (p, number) in enumerate(zip(self.plan, numbers, strict=True)):
                self.instances.append(self._start(i, p, number, bin_dir))
            await self._wait_started()
        except BaseException:
            await self._stop_all()
            if self.truth is not None:
                self.truth.close()
            raise
        log.info(
            "PX4 SIH: %d instances (%s) started, logs in %s",
            len(self.instances), ", ".join(str(x.number) for x in self.instances), self.work_dir,
        )  # fmt: skip
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self._stop_all()
        if self.truth is not None:
            self.truth.close()

    def truth_listen_ports(self) -> list[int]:
        """Where each instance's ground truth arrives (ours), in plan order."""
        assert self.truth_ports is not None
        return [self.truth_ports[1] + i for i in range(len(self.plan))]

    def kill(self, index: int) -> None:
        """Power loss: SIGKILL the instance, as a battery falling out would end its autopilot."""
        proc = self.instances[index].process
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)

    # --- start ----------------------------------------------------------------------------
    def _command_links(self) -> Path:
        """PX4's start-up script runs its commands as `px4-<name>` links to the binary; copies
        of the build that lost them (plain files) would fail, so they are made here."""
        bin_dir = self.work_dir / ".bin"
        bin_dir.mkdir(parents=True, exist_ok=True)
        px4 = self.px4_dir / "bin" / "px4"
        names = (self.px4_dir / "bin" / "commands.txt").read_text().split()
        for name in names:
            link = bin_dir / f"px4-{name}"
            if not link.is_symlink():
                link.symlink_to(px4)
        alias = bin_dir / "px4-alias.sh"
        if not alias.exists():
            alias.symlink_to(self.px4_dir / "bin" / "px4-alias.sh")
        return bin_dir

    def _start(self, index: int, p: AircraftPlan, number: int, bin_dir: Path) -> Instance:
        wd = self.work_dir / p.name
        script_dir = wd / ".rc"
        script_dir.mkdir(parents=True, exist_ok=True)
        for stale in ("parameters.bson", "parameters_backup.bson", "dataman"):
            (wd / stale).unlink(missing_ok=True)  # a fresh vehicle every flight
        gcs_local = self.gcs_base_port + index if self.qgc_link else None
        api_local, api_remote = self.fleet_base_port + index, self.api_base_port + index
        ports = self.truth_ports
        truth = None if ports is None else (ports[0] + index, ports[1] + index)
        (script_dir / "px4-rc.mavlink").write_text(mavlink_script(api_local, api_remote, gcs_local, truth))
        home = MapProjection(self.world).reproject(p.spawn_ned_m)
        env = {
            **os.environ,
            "PATH": f"{script_dir}:{bin_dir}:{os.environ.get('PATH', '/usr/bin:/bin')}",
            "PX4_SYS_AUTOSTART": "10040", "PX4_SIMULATOR": "sihsim", "PX4_SIM_MODEL": "sihsim_quadx",
            "PX4_HOME_LAT": f"{home.lat_deg:.9f}", "PX4_HOME_LON": f"{home.lon_deg:.9f}",
            "PX4_HOME_ALT": f"{home.alt_m:.3f}",
            "PX4_PARAM_MAV_SYS_ID": str(p.sysid), "PX4_PARAM_SDLOG_BACKEND": "0",
            **{f"PX4_PARAM_{k}": f"{v:.6g}" for k, v in airframe_params(self.vehicle).items()},
            **(_mocap_env() if self.positioning == "mocap" else {}),
            **{f"PX4_PARAM_{k}": f"{v:.6g}" for k, v in self.params.get(p.name, {}).items()},
        }  # fmt: skip
        out = (wd / "px4.log").open("wb")
        try:
            proc = subprocess.Popen(
                [str(self.px4_dir / "bin" / "px4"), "-d", str(self.px4_dir / "etc"), "-w", str(wd),
                 "-i", str(number)],
                cwd=wd, env=env, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                start_new_session=True,  # its own process group: stopped whole, by PID
            )  # fmt: skip
        finally:
            out.close()
        log.debug("PX4 SIH %s: instance %d, pid %d, sysid %d", p.name, number, proc.pid, p.sysid)
        return Instance(p.name, number, p.sysid, wd, proc)

    async def _wait_started(self) -> None:
        deadline = time.monotonic() + self.start_timeout_s
        waiting = list(self.instances)
        while waiting:
            for inst in list(waiting):
                if inst.process.poll() is not None:
                    raise Px4SihError(
                        f"PX4 SIH for {inst.name} (instance {inst.number}) exited with "
                        f"{inst.process.returncode}; the end of {inst.log_path}:\n{inst.log_tail()}"
                    )
                with contextlib.suppress(OSError):
                    if STARTED_LINE in inst.log_path.read_text(errors="replace"):
                        waiting.remove(inst)
            if waiting and time.monotonic() > deadline:
                inst = waiting[0]
                raise Px4SihError(
                    f"PX4 SIH for {inst.name} (instance {inst.number}) not started after "
                    f"{self.start_timeout_s:g} s; the end of {inst.log_path}:\n{inst.log_tail()}"
                )
            await asyncio.sleep(0.1)

    # --- stop -----------------------------------------------------------------------------
    async def _stop_all(self, grace_s: float = 5.0) -> None:
        for inst in self.instances:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(inst.process.pid, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        while any(i.process.poll() is None for i in self.instances) and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        for inst in self.instances:
            if inst.process.poll() is None:
                log.warning("PX4 SIH %s (pid %d) ignored SIGTERM: killing it", inst.name, inst.process.pid)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(inst.process.pid, signal.SIGKILL)
                inst.process.wait()
            for stale in (f"/tmp/px4_lock-{inst.number}", f"/tmp/px4-sock-{inst.number}"):
                Path(stale).unlink(missing_ok=True)  # ours: the instance is gone and we hold its claim
        self._claims.release()
