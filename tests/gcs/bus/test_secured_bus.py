"""The secured bus (gcs.bus.secure_config): mutual TLS with a CA the test makes, and the router's
access control by certificate name. A session without a certificate is not let in; a session
with a valid certificate of another aircraft cannot put that aircraft's state; with access
control off, the same forgeries arrive (the test can fail)."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
from pathlib import Path

import pytest
import trustme
import zenoh

from gcs.bus.payload import AgentState, encode
from gcs.bus.router import ZenohRouter
from gcs.bus.secure_config import SUPERVISOR_CN, client_config, router_config, write_configs
from gcs.bus.supervision import OrderAck, OrderServer, ask_one, who_flies
from gcs.bus.zenoh_bus import BusConfig, ZenohSession, state_key
from gcs.flight.fleet_orders import Supervised
from gcs.flight.free_ports import free_tcp_port
from gcs.flight.operator import OperatorInbox

PREFIX, AIRCRAFT, FORGERIES = "secured", ("l0", "l1", "f1"), 50
pytestmark = pytest.mark.timeout(60)


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A test CA, the router's certificate for localhost, one per aircraft and the supervisor's."""
    folder = tmp_path_factory.mktemp("pki")
    ca = trustme.CA()
    ca.cert_pem.write_to_path(str(folder / "ca.pem"))
    for name, hosts in (("router", ("localhost",)), *((n, (n,)) for n in (*AIRCRAFT, SUPERVISOR_CN))):
        cert = ca.issue_cert(*hosts, common_name=name)
        cert.private_key_pem.write_to_path(str(folder / f"{name}.key"))
        cert.cert_chain_pems[0].write_to_path(str(folder / f"{name}.pem"))
    return folder


def _file(folder: Path, name: str, config: dict) -> Path:
    path = folder / f"{name}.json5"
    path.write_text(json.dumps(config))
    return path


def _client(pki: Path, endpoint: str, name: str) -> BusConfig:
    config = client_config(pki / "ca.pem", pki / f"{name}.pem", pki / f"{name}.key")
    return BusConfig(prefix=PREFIX, mode="client", listen=(), connect=(endpoint,),
                     config_file=_file(pki, name, config))  # fmt: skip


def _forged(stamp_s: float) -> bytes:
    return encode(AgentState("l0", stamp_s, (50.0, 50.0, 10.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))


async def _forgeries_seen(pki: Path, acl: bool) -> tuple[int, bool]:
    """(forged l0 states that reached l1, whether l0's own state did) with f1 as the forger."""
    router_file = _file(pki, f"router-acl-{acl}", router_config(
        PREFIX, AIRCRAFT, pki / "ca.pem", pki / "router.pem", pki / "router.key", acl=acl))  # fmt: skip
    endpoint = f"tls/localhost:{free_tcp_port()}"
    with contextlib.ExitStack() as stack:
        stack.enter_context(ZenohRouter(listen=[endpoint], config_file=router_file))
        l0, l1, f1 = (stack.enter_context(ZenohSession(_client(pki, endpoint, n))) for n in AIRCRAFT)
        seen: list[bytes] = []
        listener = l1.zenoh.declare_subscriber(
            state_key(PREFIX, "l0"), lambda s: seen.append(s.payload.to_bytes())
        )
        await asyncio.sleep(0.5)  # the declarations reach the router
        for k in range(FORGERIES):
            f1.zenoh.put(state_key(PREFIX, "l0"), _forged(100.0 + k))
        await asyncio.sleep(0.5)
        forged = len(seen)
        l0.bus("l0").publish(AgentState("l0", 1.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        await asyncio.sleep(0.5)
        own_arrived = len(seen) == forged + 1
        listener.undeclare()
    return forged, own_arrived


def test_another_aircrafts_certificate_cannot_put_its_state(pki: Path):
    forged, own_arrived = asyncio.run(_forgeries_seen(pki, acl=True))
    assert forged == 0 and own_arrived


def test_with_access_control_off_the_same_forgeries_arrive(pki: Path):
    forged, own_arrived = asyncio.run(_forgeries_seen(pki, acl=False))
    assert forged == FORGERIES and own_arrived


def test_a_session_without_a_certificate_is_not_let_in(pki: Path):
    router_file = _file(pki, "router", router_config(
        PREFIX, AIRCRAFT, pki / "ca.pem", pki / "router.pem", pki / "router.key"))  # fmt: skip
    endpoint = f"tls/localhost:{free_tcp_port()}"
    anonymous = _file(
        pki, "anonymous", {"transport": {"link": {"tls": {"root_ca_certificate": str(pki / "ca.pem")}}}}
    )
    with ZenohRouter(listen=[endpoint], config_file=router_file):
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            ZenohSession(BusConfig(prefix=PREFIX, mode="client", listen=(), connect=(endpoint,),
                                   config_file=anonymous))  # fmt: skip
        plain = f"tcp/{endpoint.removeprefix('tls/')}"
        with pytest.raises(zenoh.ZError):
            ZenohSession(BusConfig(prefix=PREFIX, mode="client", listen=(), connect=(plain,)))


def test_only_the_supervisor_may_order_an_agent(pki: Path):
    async def main() -> tuple[OrderAck | None, OrderAck | None, str | None]:
        router_file = _file(pki, "router-orders", router_config(
            PREFIX, AIRCRAFT, pki / "ca.pem", pki / "router.pem", pki / "router.key"))  # fmt: skip
        endpoint = f"tls/localhost:{free_tcp_port()}"
        with contextlib.ExitStack() as stack:
            stack.enter_context(ZenohRouter(listen=[endpoint], config_file=router_file))
            l0, f1, sup = (stack.enter_context(ZenohSession(_client(pki, endpoint, n)))
                           for n in ("l0", "f1", SUPERVISOR_CN))  # fmt: skip
            server = OrderServer(l0, "l0", Supervised("l0", True, OperatorInbox()).handle)
            await asyncio.sleep(0.5)
            arm = {"order": "arm", "at_s": 1.0}
            by_agent = await asyncio.to_thread(ask_one, f1.zenoh, PREFIX, "l0", arm, 1.0)
            by_supervisor = await asyncio.to_thread(ask_one, sup.zenoh, PREFIX, "l0", arm, 2.0)
            alive = await asyncio.to_thread(who_flies, f1.zenoh, PREFIX, "l0", 1.0)
            server.close()
        return by_agent, by_supervisor, alive

    by_agent, by_supervisor, alive = asyncio.run(main())
    assert by_agent is None  # another aircraft's agent: its query never reached l0
    assert by_supervisor is not None and by_supervisor.aircraft == "l0"
    assert alive is not None and alive.startswith("pid ")  # yet anyone sees l0 is flown


def test_with_passwords_a_valid_certificate_needs_its_password_too(pki: Path, tmp_path: Path):
    users = tmp_path / "users.txt"
    users.write_text("l0:right horse battery\nl1:staple\nf1:x\nsupervisor:y\n")
    users.chmod(0o600)
    written = write_configs(PREFIX, AIRCRAFT, pki / "ca.pem", pki, tmp_path / "bus", users=users)
    assert all(p.stat().st_mode & 0o777 == 0o600 for p in written)
    endpoint = f"tls/localhost:{free_tcp_port()}"
    wrong = client_config(pki / "ca.pem", pki / "l0.pem", pki / "l0.key", ("l0", "wrong"))
    with ZenohRouter(listen=[endpoint], config_file=tmp_path / "bus" / "router.json5"):
        bus = BusConfig(prefix=PREFIX, mode="client", listen=(), connect=(endpoint,))
        with ZenohSession(dataclasses.replace(bus, config_file=tmp_path / "bus" / "l0.json5")) as good:
            assert len(list(good.zenoh.info.routers_zid())) == 1
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            ZenohSession(dataclasses.replace(bus, config_file=_file(tmp_path, "wrong", wrong)))
    users.chmod(0o644)
    with pytest.raises(PermissionError, match="chmod 600"):
        write_configs(PREFIX, AIRCRAFT, pki / "ca.pem", pki, tmp_path / "bus2", users=users)
