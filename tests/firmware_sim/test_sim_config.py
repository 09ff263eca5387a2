"""Vehicle-config TOML parsing and the CLI, including a real `firmware-sim` process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from sim_mav_client import Client
from typer.testing import CliRunner

from firmware_sim import cli
from firmware_sim.cli import build_config
from firmware_sim.config import ClockConfig, ImpairmentConfig, LinkImpairment, NetworkConfig
from firmware_sim.config_toml import ConfigError, load
from firmware_sim.impairment_config import link_impairment
from gcs.flight.free_ports import free_port_run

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
    config = build_config(
        4, _write(tmp_path, GOOD), NetworkConfig(), ClockConfig(), None, LinkImpairment(impairment, "down")
    )
    assert len(config.vehicles) == 4 and config.seed == 3
    assert config.vehicles[3].spawn_ned_m == (0.0, 6.0, 0.0) and config.vehicles[3].mass_kg == 0.5
    assert all(v.impairment == impairment for v in config.vehicles)
    assert all(v.uplink_impairment == ImpairmentConfig() for v in config.vehicles)


UPLINK = """
[defaults.uplink_impairment]
loss_prob = 0.2
burst_len = 4
[[vehicles]]
[vehicles.uplink_impairment]
outages_s = [[10.0, 11.5]]
"""


def test_uplink_impairments_are_read_from_the_file_and_merged_over_the_defaults(tmp_path: Path) -> None:
    loaded = load(_write(tmp_path, UPLINK))
    up = loaded.vehicles[0].uplink_impairment
    assert up == ImpairmentConfig(loss_prob=0.2, burst_len=4.0, outages_s=((10.0, 11.5),))
    assert loaded.vehicles[0].impairment == ImpairmentConfig()
    assert loaded.default_vehicle(1).uplink_impairment == ImpairmentConfig(loss_prob=0.2, burst_len=4.0)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "[[vehicles]]\n[vehicles.uplink_impairment]\nloss_prob = 1.0\n",
            r"vehicles\[0\]\.uplink_impairment\.loss_prob: expected a probability in \[0, 1\), got 1\.0",
        ),
        (
            "[defaults.impairment]\nloss_prob = 0.9\nburst_len = 2\n",
            r"defaults\.impairment\.burst_len: expected 1 or at least",
        ),
        (
            "[defaults.uplink_impairment]\noutages_s = [1, 2]\n",
            r"defaults\.uplink_impairment\.outages_s: expected a list of \[start_s, end_s\] pairs",
        ),
    ],
)
def test_bad_impairment_values_in_the_file_name_the_key(tmp_path: Path, text: str, expected: str) -> None:
    with pytest.raises(ConfigError, match=expected) as err:
        load(_write(tmp_path, text)).default_vehicle(0)
    assert "vehicles.toml" in str(err.value)


def test_direction_up_impairs_only_what_the_vehicles_receive() -> None:
    link = link_impairment("up", loss=0.1, burst_len=3.0, default_direction="down")
    config = build_config(2, None, NetworkConfig(), ClockConfig(), None, link)
    lossy = ImpairmentConfig(loss_prob=0.1, burst_len=3.0)
    assert all(v.uplink_impairment == lossy and v.impairment == ImpairmentConfig() for v in config.vehicles)


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--loss", "1.5"], "--loss: expected a probability in [0, 1), got 1.5"),
        (["--latency-ms", "-1", "--direction", "up"], "--latency-ms: expected a finite delay ≥ 0 ms"),
        (["--reorder", "0.1", "--direction", "sideways"], "--direction: expected both, down or up"),
    ],
)
def test_bad_impairment_options_exit_2_naming_the_option(
    args: list[str], expected: str, caplog: pytest.LogCaptureFixture
) -> None:
    result = CliRunner().invoke(cli.app, args)
    assert result.exit_code == 2
    assert expected in caplog.text


@pytest.mark.timeout(30)
def test_firmware_sim_process_serves_and_stops_cleanly_on_sigterm() -> None:
    base, gcs = free_port_run(2), free_port_run(1)
    client = Client(base + 1, sysid=2)
    cmd = [sys.executable, "-m", "firmware_sim.cli", "--vehicles", "2", "--base-port", str(base),
           "--local-base-port", str(free_port_run(2)), "--gcs-port", str(gcs),
           "--gcs-local-base-port", str(free_port_run(2)), "--speed", "2"]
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


def test_the_vehicle_file_names_the_signing_key_relative_to_itself(tmp_path: Path) -> None:
    (tmp_path / "keys").mkdir()
    key = tmp_path / "keys" / "fleet.key"
    key.write_text("cd" * 32 + "\n")
    key.chmod(0o600)
    config = build_config(None, _write(tmp_path, 'signing_key_file = "keys/fleet.key"\n' + GOOD),
                          NetworkConfig(), ClockConfig(), None, None)  # fmt: skip
    assert config.signing_key == bytes.fromhex("cd" * 32)
    assert "cd" not in repr(config)  # a key never reaches a log line through the config's repr
    with pytest.raises(ConfigError, match="signing_key_file"):
        load(_write(tmp_path, "signing_key_file = 3\n" + GOOD))
