"""The PX4 SIH launcher's pure parts: where the build is, the airframe, our mavlink script."""

from pathlib import Path

import pytest

from gcs.autopilot.px4_sih import (
    InstanceClaims,
    Px4SihError,
    Px4SihFleet,
    airframe_params,
    find_px4_sih,
    mavlink_script,
)
from gcs.flight.plan import flight_plan
from gcs.mission import load_mission


def test_a_missing_build_is_one_line_that_says_how_to_get_one(tmp_path, monkeypatch):
    monkeypatch.setenv("PX4_SIH_DIR", str(tmp_path / "nowhere"))
    expected = r"no PX4 SIH build \(bin/px4 and etc/\) at .*nowhere: build it with tools/px4-sih/README.md"
    with pytest.raises(Px4SihError, match=expected):
        find_px4_sih()
    with pytest.raises(Px4SihError, match="elsewhere"):
        find_px4_sih(Path("/elsewhere"))


def test_the_mission_airframe_hovers_at_its_hover_thrust_with_sihs_angular_authority():
    v = load_mission("triangle").vehicle
    p = airframe_params(v)
    assert p["SIH_MASS"] == 0.468 and p["SIH_KDV"] == 0.1 and p["MPC_THR_HOVER"] == 0.5
    assert 4 * p["SIH_T_MAX"] * v.hover_thrust == pytest.approx(v.mass_kg * v.gravity_m_s2)
    # torque per unit command over inertia stays SIH's own quadrotor's (5 N motors, Ixx 0.025)
    assert p["SIH_T_MAX"] / p["SIH_IXX"] == pytest.approx(5.0 / 0.025)


def test_our_mavlink_script_opens_only_the_flights_ports():
    script = mavlink_script(24580, 24540, None)
    assert "mavlink start -x -u 24580 -r 4000000 -f -m onboard -o 24540" in script
    assert script.count("mavlink start") == 1  # no payload, gimbal or SIH display links
    with_all = mavlink_script(24580, 24540, 18570, truth=(25000, 25100))
    assert "-u 18570" in with_all and "-m custom -o 25100" in with_all and "HIL_STATE_QUATERNION" in with_all


def test_instance_numbers_are_never_handed_out_twice():
    first, second = InstanceClaims(), InstanceClaims()
    try:
        a, b = first.claim(3), second.claim(3)
        assert not set(a) & set(b)
    finally:
        first.release()
        second.release()


def test_parameters_for_an_aircraft_not_in_the_mission_are_refused_naming_it(tmp_path):
    mission = load_mission("triangle")
    with pytest.raises(ValueError, match="PX4 parameters for aircraft not in the mission: l9"):
        Px4SihFleet(tmp_path, flight_plan(mission), None, mission.vehicle, tmp_path, 24540, 24580, False,  # type: ignore[arg-type]
                    params={"l1": {"SIM_BAT_DRAIN": 40.0}, "l9": {"SIM_BAT_DRAIN": 40.0}})  # fmt: skip


def test_a_relative_work_folder_is_made_absolute_as_px4_is_started_inside_it(tmp_path, monkeypatch):
    # `gcs fly --autopilot px4-sih` keeps PX4's folders under "logs/…": PX4, started in its
    # folder and told it again with -w, failed to create "logs/…/l0" from inside it (2026-12-17)
    monkeypatch.chdir(tmp_path)
    mission = load_mission("triangle")
    fleet = Px4SihFleet(tmp_path, flight_plan(mission), None, mission.vehicle, Path("logs/f"), 24540,  # type: ignore[arg-type]
                        24580, False)  # fmt: skip
    assert fleet.work_dir == tmp_path / "logs" / "f"
