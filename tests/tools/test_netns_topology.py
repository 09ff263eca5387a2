"""The namespaces of the netns flight (tools/netns_flight/netns.py): leaves reach the hub and
nothing else, the default namespace gets nothing, and everything is gone after the block,
whether it ends by an exception or its process is killed outright. Root and `ip netns` only."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tools.netns_flight.netns import existing_namespaces, remove_stale, star_network

pytestmark = [pytest.mark.xdist_group("netns"), pytest.mark.timeout(90)]
PREFIX = "gcsnftest"  # not the flight's: its sweep and this one's never touch each other's

CONNECT = "import socket, sys; s = socket.socket(); s.settimeout(2); sys.exit(s.connect_ex((sys.argv[1], 9)))"


@pytest.fixture(autouse=True)
def _root_and_netns() -> None:
    if os.geteuid() != 0:
        pytest.skip("needs root (ip netns, veth pairs)")
    if subprocess.run(["ip", "netns", "list"], capture_output=True, timeout=10).returncode != 0:
        pytest.skip("`ip netns` unavailable")


def _links_here() -> set[str]:
    out = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True, check=True, timeout=10)
    return {line.split(":")[1].strip() for line in out.stdout.splitlines()}


def _running(pid: int) -> bool:
    """Alive and not a zombie (whoever adopted it may not have reaped it yet)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _connect_from(net, where: str, address: str, tmp_path: Path) -> int:  # type: ignore[no-untyped-def]
    """errno of a TCP connect from `where` to `address` port 9 (nobody listens there)."""
    proc = net.start(where, [sys.executable, "-c", CONNECT, address], tmp_path / f"connect-{where}.log")
    return proc.wait(10)


def test_leaves_reach_the_hub_only_and_everything_goes_on_an_exception(tmp_path: Path):
    links_before = _links_here()
    with pytest.raises(RuntimeError, match="the test's own"), star_network(["a", "b"], prefix=PREFIX) as net:
        names = net.namespaces
        assert set(names) <= set(existing_namespaces())
        assert _links_here() == links_before  # nothing in the default namespace
        a, b = net.leaves["a"], net.leaves["b"]
        assert (a.address, a.hub_address, b.address) == ("10.231.1.2", "10.231.1.1", "10.231.2.2")
        refused, unreachable = 111, 101  # ECONNREFUSED: the hub answered; ENETUNREACH: no route
        assert _connect_from(net, "a", a.hub_address, tmp_path) == refused
        assert _connect_from(net, "a", b.address, tmp_path) == unreachable  # only through the relay
        sleeper = net.start("b", ["sleep", "60"], tmp_path / "sleep.log")
        raise RuntimeError("the test's own")
    assert sleeper.returncode == -signal.SIGTERM  # stopped by its PID
    assert not set(names) & set(existing_namespaces())
    assert _links_here() == links_before


def test_a_killed_owner_leaves_nothing_running_and_its_namespaces_are_swept(tmp_path: Path):
    owner = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from tools.netns_flight.netns import star_network
        with star_network(["a"], prefix={PREFIX!r}) as net:
            child = net.start("a", ["sleep", "60"], Path({str(tmp_path / "sleep.log")!r}))
            print(child.pid, *net.namespaces, flush=True)
            time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", owner], stdout=subprocess.PIPE, text=True,
                            cwd=Path(__file__).resolve().parents[2])  # fmt: skip
    try:
        assert proc.stdout is not None
        pid, *names = proc.stdout.readline().split()
        os.kill(proc.pid, signal.SIGKILL)  # no clean-up can run
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    deadline = time.monotonic() + 10
    while _running(int(pid)) and time.monotonic() < deadline:  # SIGKILLed with its parent
        time.sleep(0.05)
    assert not _running(int(pid))
    assert set(names) <= set(existing_namespaces())  # left behind, until...
    assert set(remove_stale(PREFIX)) >= set(names)  # ...the next run sweeps them
    assert not set(names) & set(existing_namespaces())
