"""`gcs replay` on a recorded lockstep flight: exact, sensitive to a changed controller, and
clear about a cut file."""

import pytest
from recording_kit import MISSION, lockstep_recording
from typer.testing import CliRunner

from gcs.cli import app
from gcs.replay.engine import replay
from gcs.replay.recorded import ReplayError, with_gains


@pytest.fixture(scope="module")
def recording():
    return lockstep_recording()[0]


@pytest.fixture(scope="module")
def exact(recording):
    return replay(recording)


def test_a_lockstep_flight_replays_bit_for_bit(exact, recording):
    assert exact.ticks == len(lockstep_recording()[1].trace.t_s) > 100
    assert set(exact.vehicles) == set(MISSION.agent_names)
    for name, d in exact.vehicles.items():
        assert d.ticks == exact.ticks, name
        assert (d.q, d.thrust, d.u_m_s2) == (0.0, 0.0, 0.0), name
    assert exact.largest == 0.0 and exact.truncated is None


def test_a_changed_leader_gain_is_a_divergence_of_the_leaders_only(recording):
    changed = replay(recording, gains={"k1": MISSION.leader_gains.k1 * 0.8})
    assert changed.changed
    for name in MISSION.agent_names:
        d = changed.vehicles[name]
        if name.startswith("l") and name != "l0":
            assert d.u_m_s2 > 1e-3 and d.first_diverged_tau_s is not None, name
        else:  # same recorded inputs, unchanged law: identical commands
            assert d.largest == 0.0, name


def test_check_exits_zero_when_exact_and_one_beyond_the_tolerance(recording):
    runner = CliRunner()
    ok = runner.invoke(app, ["replay", str(recording), "--check"])
    assert ok.exit_code == 0, ok.output
    assert "replay matches" in ok.output and "largest difference 0" in ok.output
    bad = runner.invoke(app, ["replay", str(recording), "--check", "--law", "pd", "--tolerance", "1e-6"])
    assert bad.exit_code == 1, bad.output
    assert "commands differ" in bad.output and "differs" in bad.output


def test_a_cut_file_replays_up_to_the_cut_and_says_how_far(recording, tmp_path):
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.35)])  # mid-mission
    partial = replay(cut)
    assert 0 < partial.ticks < len(lockstep_recording()[1].trace.t_s) and partial.largest == 0.0
    result = CliRunner().invoke(app, ["replay", str(cut), "--check"], terminal_width=200)
    assert result.exit_code == 0, result.output  # what was read replays exactly
    assert "file cut:" in result.output and "truncated or corrupt after" in result.output
    assert "replayed up to mission time" in result.output


def test_a_file_that_is_not_a_recording_is_a_clear_error(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    result = CliRunner().invoke(app, ["replay", str(junk)])
    assert result.exit_code == 2 and "no mission.toml attachment" in result.output


def test_unknown_gains_name_the_known_ones():
    with pytest.raises(ReplayError, match=r"unknown gain 'k9' \(known: .*k1"):
        with_gains(MISSION, {"k9": 1.0})
    assert with_gains(MISSION, {"follower.upsilon": 2.5}).follower_gains.upsilon == 2.5


def test_the_recorded_flight_had_the_separation_guard_acting_so_its_exactness_covers_the_guard(recording):
    from gcs.replay.ticks import read_ticks

    deltas = [a.guard_m_s2 for t in read_ticks(recording) for a in t.agents]
    assert all(d is not None for d in deltas)
    assert sum(bool(d.any()) for d in deltas) > 10
