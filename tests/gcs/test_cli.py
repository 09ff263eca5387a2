"""Bad input to `gcs simulate` / `gcs fly`: one line on stderr naming the problem, exit 2."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

import gcs.flight.session
from gcs.cli import app
from gcs.mission import resolve_mission_path

TRIANGLE = resolve_mission_path("triangle")


def run(args: list[str]):  # type: ignore[no-untyped-def]
    # A narrow terminal: a line that would wrap there must still come out whole.
    return CliRunner().invoke(app, args, terminal_width=60)


def one_error_line(result) -> str:  # type: ignore[no-untyped-def]
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    return lines[0]


@pytest.fixture
def no_flight(monkeypatch):
    """Bad input must be refused before anything flies (or opens a socket)."""

    def refuse(*args, **kwargs):
        raise AssertionError("the flight started despite bad input")

    monkeypatch.setattr(gcs.flight.session, "run_fly", refuse)


@pytest.fixture
def disconnected(tmp_path: Path) -> Path:
    text = TRIANGLE.read_text()
    old = 'edges = [["f5", "f6"], ["f6", "f7"]]'
    assert old in text
    path = tmp_path / "cut.toml"
    path.write_text(text.replace(old, 'edges = [["f5", "f6"]]'))  # f7 hears nobody
    return path


@pytest.mark.parametrize("command", ["simulate", "fly"])
def test_a_disconnected_graph_names_file_cluster_and_agent(command, disconnected, no_flight):
    line = one_error_line(run([command, "--mission", str(disconnected)]))
    assert f"{disconnected}: cluster of leader l3:" in line
    assert "every agent needs a path to its leader (f7 has none;" in line


def test_connect_count_must_match_the_missions_aircraft(no_flight):
    urls = ["udpin://127.0.0.1:14540", "udpin://127.0.0.1:14541"]
    line = one_error_line(run(["fly", "--connect", urls[0], "--connect", urls[1]]))
    assert line == (
        f"error: {TRIANGLE}: --connect gave 2 URL(s) for 11 aircraft "
        "(l0, l1, l2, l3, f1, f2, f3, f4, f5, f6, f7): give one per aircraft, in this order"
    )


@pytest.mark.parametrize(
    ("url", "problem"),
    [
        ("udpin://0.0.0.0:70000", "port 70000 out of range (0..65535)"),
        ("udpin://0.0.0.0:port", "port 'port' is not a number"),
        ("udp://localhost", "no port; expected udpin://HOST:PORT, udpout://HOST:PORT or udp://HOST:PORT"),
        ("udpout://10.0.0.2:0", "cannot send to port 0"),
        ("tcp://10.0.0.2:5760", "expected udpin://HOST:PORT, udpout://HOST:PORT or udp://HOST:PORT"),
    ],
)
def test_a_malformed_connect_url_is_refused_when_options_are_parsed(url, problem, no_flight):
    # One good URL short of the mission: the URL is checked first, as the options are parsed.
    line = one_error_line(run(["fly", "--connect", "udpin://0.0.0.0:14540", "--connect", url]))
    assert line == f"error: --connect: bad link URL {url!r}: {problem}"


def test_discovery_timeout_must_be_positive(no_flight):
    line = one_error_line(run(["fly", "--discovery-timeout", "0"]))
    assert line == "error: --discovery-timeout is a number of seconds > 0, not 0"


def test_mission_errors_keep_their_brackets(tmp_path, no_flight):
    path = tmp_path / "m.toml"
    path.write_text(TRIANGLE.read_text().replace("k2 = 4.2", "k2 = 4.2\nk3 = 1.0", 1))
    line = one_error_line(run(["simulate", "--mission", str(path)]))
    assert line == f"error: {path}: unknown key(s) in [leaders]: k3"


@pytest.mark.parametrize(
    ("text", "mode", "problem"),
    [
        ("ab" * 32 + "\n", 0o644, "others may read this signing key"),
        ("ab" * 31 + "\n", 0o600, "64 hex characters"),
        ("xy" * 32 + "\n", 0o600, "64 hex characters"),
    ],
)
def test_a_bad_signing_key_file_is_refused(tmp_path, text, mode, problem, no_flight):
    key = tmp_path / "fleet.key"
    key.write_text(text)
    key.chmod(mode)
    for command in (["fly"], ["agent", "--aircraft", "l0", "--connect", "udpin://0.0.0.0:14540",
                              "--zenoh-connect", "tcp/127.0.0.1:7447"]):  # fmt: skip
        assert problem in one_error_line(run([*command, "--signing-key", str(key)]))


def test_signing_is_refused_on_a_px4_sih_build_without_it(tmp_path, no_flight):
    key = tmp_path / "fleet.key"
    key.write_text("ab" * 32 + "\n")
    key.chmod(0o600)
    line = one_error_line(run(["fly", "--autopilot", "px4-sih", "--signing-key", str(key)]))
    assert "no MAVLink signing" in line


@pytest.mark.parametrize(
    ("args", "problem"),
    [
        (["--aircraft", "l0", "--aircraft", "l1", "--connect", "udpin://0.0.0.0:14540"],
         "one --connect per --aircraft, in its order: 2 aircraft, 1 links"),
        (["--aircraft", "l0", "--aircraft", "l0", "--connect", "udpin://0.0.0.0:14540",
          "--connect", "udpin://0.0.0.0:14541"], "names each aircraft once: l0, l0"),
        (["--aircraft", "l0", "--aircraft", "x9", "--connect", "udpin://0.0.0.0:14540",
          "--connect", "udpin://0.0.0.0:14541"], "no aircraft 'x9'"),
    ],
)  # fmt: skip
def test_a_group_agent_needs_a_link_per_aircraft_each_named_once(args, problem):
    line = one_error_line(run(["agent", *args, "--zenoh-connect", "tcp/127.0.0.1:7447"]))
    assert problem in line


@pytest.mark.parametrize(
    ("args", "problem"),
    [
        (["--distributed", "--aircraft-per-agent", "0"], "--aircraft-per-agent is 1 or more"),
        (["--aircraft-per-agent", "2"], "groups the agents of --distributed"),
    ],
)
def test_aircraft_per_agent_is_a_positive_count_of_distributed_flights(args, problem, no_flight):
    assert problem in one_error_line(run(["fly", *args]))
