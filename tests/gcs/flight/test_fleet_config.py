"""The mission's fleet as a firmware-sim vehicle-config file is the fleet `gcs fly` starts itself."""

from pathlib import Path

from firmware_sim.config_toml import load
from gcs.autopilot.mock import fleet_vehicles, vehicle_config_toml
from gcs.flight.plan import flight_plan
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml


def test_the_file_loads_into_the_same_vehicles(tmp_path: Path):
    for mission in (load_mission("triangle"), _generated(tmp_path)):
        plan = flight_plan(mission)
        path = tmp_path / "fleet.toml"
        path.write_text(vehicle_config_toml(mission, plan))
        assert load(path).vehicles == fleet_vehicles(mission, plan)


def _generated(tmp_path: Path):  # type: ignore[no-untyped-def]
    path = tmp_path / "gen.toml"
    path.write_text(generate_mission_toml(4, 3))
    return load_mission(str(path))
