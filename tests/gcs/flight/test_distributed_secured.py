"""`gcs fly --distributed` on a secured bus (mutual TLS, the router's access control), attacked.

A test CA certifies the router, the supervisor and each aircraft (`gcs bus-config` writes their
zenoh configurations). While the three-aircraft mission flies, two intruders try: a session
without a certificate (it never gets in), and one holding f1_1's valid certificate that puts
forged states on l0's key (the leader every other aircraft steers by). None of the forgeries
may reach any agent: their marker appears nowhere in the flight's merged record, and every
aircraft flies and lands. It can fail: with the router's access control off (measured
2026-12-16), 421 messages of l1's and f1_1's control and bus channels carried the marker.
The same flight flown clean first is the reference: the attacked flight's trajectory is the
clean one's to the bit (the fleet's decisions are agreed instants on simulated time,
gcs.flight.agreed_instants, so a distributed lockstep flight repeats).
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import trustme
import zenoh

from gcs.bus.payload import AgentState, encode
from gcs.bus.secure_config import SUPERVISOR_CN, client_config, write_configs
from gcs.bus.zenoh_bus import BusConfig, ZenohSession, state_key
from gcs.flight.free_ports import free_port_run, free_tcp_port
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.record.reader import read_messages

MARKER_M = 4242.0  # the forged states' north position: no real state is anywhere near it
FORGERIES = 200
pytestmark = [pytest.mark.timeout(300), pytest.mark.xdist_group("distributed")]


def _pki(folder: Path, names: tuple[str, ...]) -> Path:
    certs = folder / "certs"
    certs.mkdir()
    ca = trustme.CA()
    ca.cert_pem.write_to_path(str(folder / "ca.pem"))
    for name in ("router", SUPERVISOR_CN, *names):
        # Client certificates need a DNS name too; agent names may hold "_", which DNS may not.
        host = "localhost" if name == "router" else f"{name.replace('_', '-')}.agents.invalid"
        cert = ca.issue_cert(host, common_name=name)
        cert.private_key_pem.write_to_path(str(certs / f"{name}.key"))
        cert.cert_chain_pems[0].write_to_path(str(certs / f"{name}.pem"))
    return certs


class Intruders(threading.Thread):
    """Once the router answers: an anonymous session tries to get in; f1_1's certificate puts
    forged l0 states, FORGERIES of them at 20 Hz."""

    def __init__(self, folder: Path, certs: Path, endpoint: str) -> None:
        super().__init__(daemon=True)
        self.endpoint = endpoint
        anonymous = {"transport": {"link": {"tls": {"root_ca_certificate": str(folder / "ca.pem")}}}}
        (folder / "anonymous.json5").write_text(json.dumps(anonymous))
        (folder / "forger.json5").write_text(
            json.dumps(client_config(folder / "ca.pem", certs / "f1_1.pem", certs / "f1_1.key"))
        )
        self.folder = folder
        self.anonymous_refused = 0
        self.forged = 0
        self.error: BaseException | None = None

    def _config(self, name: str) -> BusConfig:
        return BusConfig(mode="client", listen=(), connect=(self.endpoint,), config_file=self.folder / name)

    def run(self) -> None:
        try:
            forger = self._session_once_the_router_is_up()
            for k in range(FORGERIES):
                state = AgentState("l0", 1e6 + k, (MARKER_M, 0.0, -5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
                forger.zenoh.put(state_key(BusConfig().prefix, "l0"), encode(state))
                self.forged += 1
                time.sleep(0.05)
            forger.close()
            try:
                ZenohSession(self._config("anonymous.json5")).close()
            except zenoh.ZError:
                self.anonymous_refused += 1
        except BaseException as exc:  # reported by the test
            self.error = exc

    def _session_once_the_router_is_up(self) -> ZenohSession:
        deadline = time.monotonic() + 60.0
        while True:
            try:
                return ZenohSession(self._config("forger.json5"))
            except zenoh.ZError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)


def _fly(tmp_path: Path, mission_path: Path, label: str, intruders: Intruders | None = None) -> Path:
    endpoint = f"tls/localhost:{free_tcp_port()}" if intruders is None else intruders.endpoint
    record, summary = tmp_path / f"{label}.mcap", tmp_path / f"{label}.json"
    cmd = [
        sys.executable, "-m", "gcs.cli", "fly", "--distributed", "--mission", str(mission_path),
        "--duration", "4", "--record", str(record), "--summary-json", str(summary), "--no-qgc-link",
        "--base-port", str(free_port_run(3)), "--fleet-base-port", str(free_port_run(3)),
        "--zenoh-listen", endpoint, "--zenoh-config-dir", str(tmp_path / "bus"),
    ]  # fmt: skip
    if intruders is not None:
        intruders.start()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    if intruders is not None:
        intruders.join(60)
    assert summary.exists(), done.stdout + done.stderr
    phases = json.loads(summary.read_text())["phases"]
    assert set(phases.values()) == {"done"}, phases
    return record


def _trajectory(record: Path) -> dict[str, list[object]]:
    """What an accepted forgery would change: every agent's control, setpoint and bus messages,
    byte for byte, the fleet's decisions (arm, start, land) with their instants, and every
    aircraft's position and velocity from the arming on. (Before it, in the first 0.1 s, which
    frame of the fleet's first one an agent read in its first period still varies with process
    start-up, and with it the phase of that aircraft's attitude stream: docs/security.md.)"""
    out: dict[str, list[object]] = {}
    armed_s = None
    for m in read_messages(record):
        if m.topic.startswith("/agent/") and m.topic.rsplit("/", 1)[1] in ("control", "setpoint", "bus"):
            out.setdefault(m.topic, []).append(m.data)
        elif m.topic == "/events":
            e = json.loads(m.data)
            if e["kind"] in ("preflight_passed", "mission_start", "land"):
                out.setdefault("decisions", []).append((e["kind"], e["t_s"]))
                armed_s = e["t_s"] if e["kind"] == "preflight_passed" and armed_s is None else armed_s
        elif m.topic.startswith("/vehicle/") and m.topic.endswith("/telemetry"):
            tel = json.loads(m.data)
            if armed_s is not None and tel["t_s"] >= armed_s:
                out.setdefault(m.topic, []).append((tel["t_s"], tel["pos_ned_m"], tel["vel_ned_m_s"]))
    return out


def test_intruders_on_a_secured_bus_change_nothing_in_the_flight(tmp_path: Path):
    mission_path = tmp_path / "three.toml"
    mission_path.write_text(generate_mission_toml(1, 1))
    names = load_mission(str(mission_path)).agent_names
    certs = _pki(tmp_path, names)
    write_configs(BusConfig().prefix, names, tmp_path / "ca.pem", certs, tmp_path / "bus")
    clean = _trajectory(_fly(tmp_path, mission_path, "clean"))
    intruders = Intruders(tmp_path, certs, f"tls/localhost:{free_tcp_port()}")
    record = _fly(tmp_path, mission_path, "attacked", intruders)
    assert intruders.error is None, intruders.error
    assert intruders.forged == FORGERIES and intruders.anonymous_refused == 1
    marker = json.dumps(MARKER_M).encode()
    for part in (record, *sorted((tmp_path / "attacked-agents").glob("*.mcap"))):
        leaked = [m.topic for m in read_messages(part) if marker in m.data]
        assert leaked == [], (part.name, leaked[:5])
    attacked = _trajectory(record)
    assert sorted(attacked) == sorted(clean) and len(clean) == 3 * 3 + 1 + 3
    for key, messages in clean.items():
        assert attacked[key] == messages, f"{key}: the attacked flight differs from the clean one"
