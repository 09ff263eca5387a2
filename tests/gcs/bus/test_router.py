"""The zenoh router: clients meet through it (and only through it), in-process and as `gcs router`."""

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import zenoh
from test_zenoh_bus import Z, free_tcp_port, publish_until_seen
from typer.testing import CliRunner

from gcs.bus.payload import AgentState
from gcs.bus.router import RouterError, ZenohRouter
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.cli import app

pytestmark = pytest.mark.timeout(60)


def client_config(prefix: str, router: str) -> BusConfig:
    """How an agent on another machine meets the others: a client of the router, listening nowhere."""
    return BusConfig(prefix=prefix, mode="client", listen=(), connect=(router,))


def test_two_clients_meet_through_the_router_and_not_without_it():
    async def main():  # type: ignore[no-untyped-def]
        router = ZenohRouter(listen=[f"tcp/127.0.0.1:{free_tcp_port()}"]).open()
        try:
            config = client_config("test_router", router.endpoints[0])
            with ZenohSession(config) as machine_a, ZenohSession(config) as machine_b:
                assert [str(z) for z in machine_a.zenoh.info.routers_zid()] == [router.zid]
                l1, f1 = machine_a.bus("l1"), machine_b.bus("f1")
                f1.subscribe(["l1"])
                await publish_until_seen(l1, f1, "l1", 0.5)
                router.close()  # the clients are left alone: nothing joins them any more
                for k in range(50):
                    l1.publish(AgentState("l1", 1.0 + 0.02 * k, (4.0, 5.0, 6.0), Z, Z))
                    await asyncio.sleep(0.02)
                latest = f1.latest("l1")
                assert latest is not None and latest.stamp_s == 0.5
        finally:
            router.close()

    asyncio.run(main())


def test_listening_on_port_0_tells_the_port_it_got():
    with ZenohRouter(listen=["tcp/127.0.0.1:0"]) as router:
        (endpoint,) = router.endpoints
        host, _, port = endpoint.removeprefix("tcp/").rpartition(":")
        assert host == "127.0.0.1" and int(port) > 0
        with ZenohSession(client_config("test_router_port0", endpoint)) as client:
            assert [str(z) for z in client.zenoh.info.routers_zid()] == [router.zid]


def test_a_port_already_taken_is_an_error_naming_the_endpoint():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        endpoint = f"tcp/127.0.0.1:{taken.getsockname()[1]}"
        with pytest.raises(RouterError, match=f"cannot start a zenoh router listening on {endpoint}: "):
            ZenohRouter(listen=[endpoint]).open()
    with pytest.raises(ValueError, match="at least one endpoint"):
        ZenohRouter(listen=[])


def _connect_when_up(endpoint: str, proc: subprocess.Popen[str], timeout_s: float = 20.0) -> zenoh.Session:
    """A client session to the router once it listens (a client cannot open before that)."""
    config = client_config("test_router_cli", endpoint).zenoh_config()
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return zenoh.open(config)
        except zenoh.ZError:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def test_gcs_router_accepts_a_client_and_stops_on_sigterm_with_exit_0():
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    cmd = [sys.executable, "-m", "gcs.cli", "router", "--listen", endpoint]
    env = {**os.environ, "COLUMNS": "1000"}  # one log record, one line
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        client = _connect_when_up(endpoint, proc)
        try:
            (zid,) = (str(z) for z in client.info.routers_zid())
            reply = next(iter(client.get(f"@/{zid}/router", timeout=2.0)))  # it routes our query
            assert json.loads(reply.ok.payload.to_string())["locators"] == [endpoint]
        finally:
            client.close()
        os.kill(proc.pid, signal.SIGTERM)
        out, _ = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out
    assert f"zenoh router {zid} listening on {endpoint}" in out
    assert "SIGTERM: closing the zenoh router" in out and "Traceback" not in out


def test_gcs_router_with_a_bad_endpoint_says_so_in_one_line_and_exits_2():
    result = CliRunner().invoke(app, ["router", "--listen", "tcp/127.0.0.1"])
    assert result.exit_code == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith("error: cannot start a zenoh router listening on tcp/127.0.0.1: ")
