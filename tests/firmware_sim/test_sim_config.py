"""Vehicle-config TOML parsing and the CLI, including a real `firmware-sim` process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from sim_mav_client import Client
from sim_testkit import free_port_block

from firmware_sim.cli import build_config
from firmware_sim.config import ClockConfig, ImpairmentConfig, NetworkConfig
from firmware_sim.config_toml import ConfigError, load

GOOD = """
seed = 3
[home]
lat_deg = 47.0
[defaults]
mass_kg = 0.5
[defaults.params]
COM_OF_LOSS_T = 0.5
[[vehicles]]
spawn_ned_m = [1, 2, 0]
[[vehicles]]
spawn_ned_m = [3, 4, 0]
wind_ned_m_s = [1, 0, 0]
[vehicles.impairment]
loss_prob = 0.1
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "vehicles.toml"
    path.write_text(text)
    return path


def test_vehicle_file_is_parsed_into_frozen_configs(tmp_path: Path) -> None:
    loaded = load(_write(tmp_path, GOOD))
    first, second = loaded.vehicles
    assert (loaded.seed, loaded.home.lat_deg) == (3, 47.0)
    assert first.spawn_ned_m == (1.0, 2.0, 0.0) and first.mass_kg == 0.5
    assert second.wind_ned_m_s == (1.0, 0.0, 0.0) and second.impairment.loss_prob == 0.1
    assert dict(second.params) == {"COM_OF_LOSS_T": 0.5}
    assert first.impairment == ImpairmentConfig()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[defaults]\nmass = 1\n", r"defaults\.mass: unknown key"),
        ("[defaults]\nmass_kg = 'heavy'\n", r"defaults\.mass_kg: expected a number"),
        ("[[vehicles]]\nspawn_ned_m = [1, 2]\n", r"vehicles\[0\]\.spawn_ned_m: expected a list"),
        ("[defaults.params]\nNOPE = 1\n", r"defaults\.params: expected known parameter"),
        ("[[vehicles]]\n[vehicles.impairment]\nloss = 1\n", r"impairment\.loss: unknown"),
        ("color = 'red'\n", "unknown top-level key"),
        ("[home\n", "vehicles.toml"),
    ],
)
def test_config_errors_name_file_key_and_expectation(tmp_path: Path, text: str,
                                                     expected: str) -> None:
    with pytest.raises(ConfigError, match=expected) as err:
        load(_write(tmp_path, text))
    assert "vehicles.toml" in str(err.value)


def test_cli_options_override_the_file(tmp_path: Path) -> None:
    impairment = ImpairmentConfig(loss_prob=0.2)
    config = build_config(4, _write(tmp_path, GOOD), NetworkConfig(), ClockConfig(), None,
                          impairment)
    assert len(config.vehicles) == 4 and config.seed == 3
    assert config.vehicles[3].spawn_ned_m == (0.0, 6.0, 0.0) and config.vehicles[3].mass_kg == 0.5
    assert all(v.impairment == impairment for v in config.vehicles)


@pytest.mark.timeout(30)
def test_firmware_sim_process_serves_and_stops_cleanly_on_sigterm() -> None:
    base, gcs = free_port_block(2), free_port_block(1)
    client = Client(base + 1, sysid=2)
    cmd = [sys.executable, "-m", "firmware_sim.cli", "--vehicles", "2", "--base-port", str(base),
           "--local-base-port", str(free_port_block(2)), "--gcs-port", str(gcs),
           "--gcs-local-base-port", str(free_port_block(2)), "--speed", "2"]
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen(cmd, cwd=root, env={**os.environ, "PYTHONPATH": str(root)},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        heartbeat = client.heartbeat(timeout_s=15)
        assert heartbeat.autopilot == 12
        proc.send_signal(signal.SIGTERM)
        output, _ = proc.communicate(timeout=10)
    finally:
        client.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output
    assert "stopped cleanly" in output
