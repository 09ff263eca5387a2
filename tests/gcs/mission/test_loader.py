import dataclasses
from pathlib import Path

import pytest

from gcs.control.graph import GraphError
from gcs.flight.transit_stage import TransitGuard
from gcs.mission import MissionConfigError, load_mission, resolve_mission_path

TRIANGLE = resolve_mission_path("triangle")


def variant(tmp_path: Path, old: str, new: str) -> str:
    text = TRIANGLE.read_text()
    assert old in text
    path = tmp_path / "m.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def test_triangle_has_the_papers_values():
    m = load_mission("triangle")
    assert m.agent_names == ("l0", "l1", "l2", "l3", "f1", "f2", "f3", "f4", "f5", "f6", "f7")
    assert (m.leader_gains.k1, m.leader_gains.k2, m.leader_gains.alpha1) == (3.5, 4.2, 0.8)
    assert m.leader_gains.alpha2 == pytest.approx(2 * 0.8 / 1.8)
    assert m.vehicle.mass_kg == 0.468 and m.vehicle.drag_n_s_m == 0.1
    assert [l.b for l in m.leaders] == [1.0, 0.0, 0.0]
    assert m.follower_gains.upsilon == 2.0 and m.follower_gains.beta0 == 1.1


def test_unknown_key_names_file_and_key(tmp_path):
    path = variant(tmp_path, "k2 = 4.2", "k2 = 4.2\nk3 = 1.0")
    with pytest.raises(MissionConfigError, match=r"m\.toml: unknown key\(s\) in \[leaders\]: k3"):
        load_mission(path)


def test_wrong_type_names_key_and_expectation(tmp_path):
    path = variant(tmp_path, "k1 = 3.5", 'k1 = "fast"')
    with pytest.raises(MissionConfigError, match=r"key 'leaders.k1': expected a finite number, got 'fast'"):
        load_mission(path)


def test_bad_alpha_is_explained(tmp_path):
    with pytest.raises(MissionConfigError, match="0 < alpha1 < 1"):
        load_mission(variant(tmp_path, "alpha1 = 0.8", "alpha1 = 1.5"))


def test_edge_to_unknown_follower(tmp_path):
    with pytest.raises(MissionConfigError, match=r"clusters\[0\]\.edges"):
        load_mission(variant(tmp_path, 'edges = [["f1", "f2"]]', 'edges = [["f1", "f9"]]'))


def test_disconnected_cluster_is_rejected_naming_file_and_cluster(tmp_path):
    path = variant(tmp_path, 'edges = [["f5", "f6"], ["f6", "f7"]]', 'edges = [["f5", "f6"]]')
    with pytest.raises(
        MissionConfigError, match=r"m\.toml: cluster of leader l3: .*path to its leader"
    ) as err:
        load_mission(path)
    assert isinstance(err.value.__cause__, GraphError)


def test_leader_graph_without_a_path_to_l0_is_rejected(tmp_path):
    path = variant(tmp_path, "b = 1.0", "b = 0.0")
    with pytest.raises(MissionConfigError, match=r"m\.toml: leader graph \(L \+ B\)"):
        load_mission(path)


def test_unknown_mission_name_lists_known():
    with pytest.raises(MissionConfigError, match=r"known: .*triangle"):
        load_mission("hexagon")


def test_invalid_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[mission\n")
    with pytest.raises(MissionConfigError, match="not valid TOML"):
        load_mission(str(path))


def test_site_and_the_field_stages_are_read_with_clear_errors(tmp_path):
    m = load_mission("triangle")
    assert (m.site.lat_deg, m.site.lon_deg, m.site.alt_m) == (47.397742, 8.545594, 489.4)
    assert m.prediction.enabled and m.prediction.horizon_paper_s == (0.12, 0.12, 0.05)
    assert m.disturbance_observer.enabled and m.telemetry.velocity_bias_tau_s == 0.05
    with pytest.raises(MissionConfigError, match=r"key 'site.lat_deg': expected a latitude"):
        load_mission(variant(tmp_path, "lat_deg = 47.397742", "lat_deg = 147.0"))
    no_site = variant(tmp_path, "[site]\nlat_deg = 47.397742\nlon_deg = 8.545594\nalt_m = 489.4\n", "")
    assert load_mission(no_site).site is None
    bad = variant(tmp_path, "[vehicle]", "[prediction]\nhorizontal_s = 3.0\n\n[vehicle]")
    expected = r"key 'prediction.horizontal_s': expected a delay of 0 to 1 s"
    with pytest.raises(MissionConfigError, match=expected):
        load_mission(bad)


def test_per_autopilot_objectives_override_only_what_they_name(tmp_path):
    m = load_mission("triangle")
    ideal, mock = m.objectives_for("ideal-mock"), m.objectives_for("mock")
    assert (ideal.settle_threshold_m, ideal.steady_error_max_m) == (0.05, 0.05)
    assert ideal.min_separation_m == mock.min_separation_m == 0.12 and mock.settle_threshold_m == 0.25
    assert m.objectives_for("connect") == mock
    assert m.objectives_for("px4-sih") == dataclasses.replace(mock, min_separation_m=0.1)
    table = "\n[objectives.ideal-mock]\n"
    typo = variant(tmp_path, table, table + "settle_whithin_s = 3\n")
    expected = r"unknown key\(s\) in \[objectives.ideal-mock\]: settle_whithin_s"
    with pytest.raises(MissionConfigError, match=expected):
        load_mission(typo)


def test_link_names_a_signing_key_file_relative_to_the_mission(tmp_path):
    assert load_mission("triangle").link.signing_key_file is None
    mission = load_mission(variant(tmp_path, "[safety]", '[link]\nsigning_key_file = "fleet.key"\n[safety]'))
    assert mission.link.signing_key_file == tmp_path / "fleet.key"
    with pytest.raises(MissionConfigError, match="signing_key_file"):
        load_mission(variant(tmp_path, "[safety]", "[link]\nsigning_key_file = 7\n[safety]"))


def test_stale_telemetry_is_a_time_in_seconds_or_0_for_off(tmp_path):
    assert load_mission("triangle").safety.stale_telemetry_s == 0.5
    off = variant(tmp_path, "stale_telemetry_s = 0.5", "stale_telemetry_s = 0")
    assert load_mission(off).safety.stale_telemetry_s == 0.0
    bad = variant(tmp_path, "stale_telemetry_s = 0.5", "stale_telemetry_s = -0.1")
    with pytest.raises(MissionConfigError, match=r"stale_telemetry_s.*a time in seconds >= 0 \(0: off\)"):
        load_mission(bad)


def test_the_transit_guards_lag_is_the_missions_and_a_time_in_seconds(tmp_path):
    assert load_mission("triangle").safety.transit_response_s == 0.5
    slower = load_mission(variant(tmp_path, "transit_response_s = 0.5", "transit_response_s = 0.8"))
    assert TransitGuard(slower.safety, None).params.response_s == 0.8  # type: ignore[arg-type]
    bad = variant(tmp_path, "transit_response_s = 0.5", "transit_response_s = -0.2")
    with pytest.raises(MissionConfigError, match=r"transit_response_s.*a time in seconds >= 0"):
        load_mission(bad)
