"""Network namespaces for one test run: a hub wired to leaves by veth pairs, and its processes.

`with star_network(["router", "fleet", "agents-a"]) as net:` makes a hub namespace and one
namespace per leaf, each leaf joined to the hub by its own veth pair on a private /24 of
10.231.0.0/16 (leaf k: hub 10.231.k.1, leaf 10.231.k.2), loopback up, IPv6 off, and no
forwarding in the hub: a leaf reaches another only through a process in the hub (the relay).
The default namespace gets no interface and no address. Names carry a prefix, this process's
PID and a random tag, so runs side by side never share one; the addresses repeat between runs
but live only inside each run's own namespaces.

`net.start(where, argv, log)` runs a command inside a namespace (`ip netns exec`, which execs
it: the PID recorded is the command's own). On exit, however the block ends (an exception,
Ctrl-C, pytest's timeout), every started process is stopped by its PID (SIGTERM, SIGKILL after
a timeout), then every namespace is deleted, and with it its veth ends; the signals that would
interrupt that wait until it is done. Started processes get SIGKILL if this process dies
without cleaning up (SIGKILL to the test), and the next run deletes the namespaces a dead run
left (prefix, dead PID, nobody inside).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import os
import re
import secrets
import signal
import subprocess
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

log = logging.getLogger(__name__)
NAME_PREFIX = "gcsnf"
SUBNET = "10.231"
HUB = "relay"
STOP_TIMEOUT_S = 10.0
_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)  # loaded before any fork: the child only calls it
_DEFERRED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)  # SIGALRM: pytest-timeout's


@dataclass(frozen=True)
class Leaf:
    role: str
    namespace: str
    address: str  # its end of the veth pair
    hub_address: str  # the hub's end, on the leaf's subnet: where the relay listens for it


@dataclass
class StarNetwork:
    hub: str  # the hub's namespace
    leaves: dict[str, Leaf]
    started: list[subprocess.Popen[bytes]] = field(default_factory=list)

    @property
    def namespaces(self) -> list[str]:
        return [leaf.namespace for leaf in self.leaves.values()] + [self.hub]

    def namespace(self, where: str) -> str:
        return self.hub if where == HUB else self.leaves[where].namespace

    def start(
        self, where: str, argv: Sequence[str], log_path: Path, env: dict[str, str] | None = None,
        nice: int = 0,
    ) -> subprocess.Popen[bytes]:  # fmt: skip
        """Run `argv` in the namespace of `where` (a leaf's role, or "relay": the hub), its output
        to `log_path`, at scheduling priority `nice`; in a session of its own, so the terminal's
        Ctrl-C reaches only this process, which then stops it in order."""
        # Wide lines for Rich's log handler: a log file is read whole, not in an 80-column terminal.
        env = {**os.environ, "COLUMNS": "200"} if env is None else env
        with log_path.open("wb") as out:
            proc = subprocess.Popen(
                ["ip", "netns", "exec", self.namespace(where), *argv], stdin=subprocess.DEVNULL,
                stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                preexec_fn=functools.partial(_in_child, nice),
            )  # fmt: skip
        self.started.append(proc)
        log.info("started pid %d in %s: %s", proc.pid, where, " ".join(argv))
        return proc

    def stop(self, proc: subprocess.Popen[bytes], timeout_s: float = STOP_TIMEOUT_S) -> int:
        """SIGTERM to its PID, SIGKILL if it has not ended within `timeout_s`; its exit status."""
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                log.warning("pid %d did not stop within %.0f s: SIGKILL", proc.pid, timeout_s)
                with contextlib.suppress(ProcessLookupError):
                    proc.kill()
                proc.wait()
        return proc.returncode

    def stop_all(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Every started process still running: SIGTERM to all, SIGKILL to those still running
        `timeout_s` later, so the clean-up takes one timeout, not one per process."""
        running = [p for p in self.started if p.poll() is None]
        for proc in running:
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        for proc in running:
            try:
                proc.wait(max(deadline - time.monotonic(), 0.0))
            except subprocess.TimeoutExpired:
                log.warning("pid %d did not stop within %.0f s: SIGKILL", proc.pid, timeout_s)
                with contextlib.suppress(ProcessLookupError):
                    proc.kill()
                proc.wait()


def _in_child(nice: int) -> None:
    """In the child before exec: SIGKILL when the test process dies, even by SIGKILL; its priority."""
    _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if nice:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
        # Its own session is its own autogroup (kernel.sched_autogroup_enabled): the CPU is shared
        # between groups first, so a process's nice counts only once its group's is set too.
        with contextlib.suppress(OSError), open("/proc/self/autogroup", "w") as group:
            group.write(str(nice))


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=10)


def _in(ns: str, *argv: str) -> None:
    subprocess.run(["ip", "netns", "exec", ns, *argv], check=True, capture_output=True, timeout=10)


def existing_namespaces() -> list[str]:
    out = subprocess.run(["ip", "netns", "list"], check=True, capture_output=True, text=True, timeout=10)
    return [line.split()[0] for line in out.stdout.splitlines() if line.strip()]


def _pids_in(ns: str) -> list[int]:
    out = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, timeout=10)
    return [int(p) for p in out.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(prefix: str = NAME_PREFIX) -> list[str]:
    """Delete the namespaces of runs that died without cleaning up: this prefix, a PID that no
    longer exists, and no process inside. Those of live runs, or still occupied, are left."""
    removed = []
    pattern = re.compile(rf"^{re.escape(prefix)}(\d+)-")
    for ns in existing_namespaces():
        m = pattern.match(ns)
        if m and not _alive(int(m.group(1))) and not _pids_in(ns):
            _ip("netns", "del", ns)
            removed.append(ns)
    if removed:
        log.warning("deleted %d namespaces left by dead runs: %s", len(removed), ", ".join(removed))
    return removed


@contextlib.contextmanager
def star_network(roles: Sequence[str], prefix: str = NAME_PREFIX) -> Iterator[StarNetwork]:
    """A hub ("relay") and one namespace per role, wired as the module says; all gone on exit."""
    if HUB in roles or len(set(roles)) != len(roles) or not 0 < len(roles) < 255:
        raise ValueError(f"roles must be distinct, fewer than 255, none named {HUB!r}: {list(roles)}")
    remove_stale(prefix)
    tag = f"{prefix}{os.getpid()}-{secrets.token_hex(3)}"
    created: list[str] = []
    net = StarNetwork(f"{tag}-{HUB}", {})
    try:
        for ns in [net.hub, *(f"{tag}-{r}" for r in roles)]:
            _ip("netns", "add", ns)
            created.append(ns)
            _quiet(ns)
        for k, role in enumerate(roles, start=1):
            leaf = Leaf(role, f"{tag}-{role}", f"{SUBNET}.{k}.2", f"{SUBNET}.{k}.1")
            _wire(net.hub, leaf, f"to-{role}"[:15])
            net.leaves[role] = leaf
        yield net
    finally:
        with _signals_deferred():
            _tear_down(net, created)


def _quiet(ns: str) -> None:
    """Loopback up, no IPv6 (no link-local chatter on the veths), no forwarding between links."""
    _ip("-n", ns, "link", "set", "lo", "up")
    _in(ns, "sysctl", "-qw", "net.ipv6.conf.all.disable_ipv6=1", "net.ipv6.conf.default.disable_ipv6=1",
        "net.ipv4.ip_forward=0")  # fmt: skip


def _wire(hub: str, leaf: Leaf, hub_dev: str) -> None:
    # Both ends are created in their namespaces: nothing appears in the default one, not even briefly.
    peer = ("peer", "name", "to-hub", "netns", leaf.namespace)
    _ip("link", "add", hub_dev, "netns", hub, "type", "veth", *peer)
    _ip("-n", hub, "addr", "add", f"{leaf.hub_address}/24", "dev", hub_dev)
    _ip("-n", leaf.namespace, "addr", "add", f"{leaf.address}/24", "dev", "to-hub")
    _ip("-n", hub, "link", "set", hub_dev, "up")
    _ip("-n", leaf.namespace, "link", "set", "to-hub", "up")


def _tear_down(net: StarNetwork, created: list[str]) -> None:
    try:
        net.stop_all()
    finally:
        for ns in reversed(created):
            # Only our processes can be in a namespace with our random name: what the started
            # ones left behind (a child of theirs) would keep its veths alive after the delete.
            for pid in _pids_in(ns):
                log.error("pid %d still in %s after its processes stopped: SIGKILL", pid, ns)
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            result = subprocess.run(["ip", "netns", "del", ns], capture_output=True, text=True, timeout=10)
            if result.returncode != 0:
                log.error("could not delete namespace %s: %s", ns, result.stderr.strip())
        left = sorted(set(created) & set(existing_namespaces()))
        if left:
            raise RuntimeError(f"namespaces not deleted: {', '.join(left)}")
        log.info("deleted namespaces %s", ", ".join(created))


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Ctrl-C, SIGTERM or pytest's timeout during the clean-up take effect after it, not in it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def defer(signum: int, _frame: FrameType | None) -> None:
        caught.append(signum)

    previous = {sig: signal.signal(sig, defer) for sig in _DEFERRED_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(caught):
            signal.raise_signal(sig)
