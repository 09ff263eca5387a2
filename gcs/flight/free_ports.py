"""Free loopback ports (UDP ranges, a TCP port), for tests and benchmarks that must not use the defaults."""

from __future__ import annotations

import os
import random
import socket
from pathlib import Path

LOWEST_PORT = 20000  # above PX4 SITL's own ports (14540-18600)


def _below_the_ephemeral_range() -> int:
    """Where the kernel's own port choices start (Linux: 32768): a run picked below it cannot be
    taken between the check and the bind by a socket the kernel gives a port to (a client's
    UDP or TCP socket), only by another test's pick."""
    try:
        low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        low = 32768
    return max(low, 24000)


def _this_workers_share(low: int, high: int) -> tuple[int, int]:
    """The slice of [low, high) that this pytest-xdist worker picks from (all of it outside
    xdist): a port is only ours once bound, and a test often binds it seconds after the pick
    (a vehicle's start-up), so parallel workers must never pick the same one."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    if not worker.startswith("gw") or count < 2:
        return low, high
    index = int(worker[2:]) % count
    share = (high - low) // count
    return low + index * share, low + (index + 1) * share


_cursors: dict[tuple[int, int], int] = {}  # per share: where this process's next pick starts


def _bindable(base: int, count: int) -> int | None:
    """None if ports base..base+count-1 all bind now, else the first one that does not."""
    socks = []
    try:
        for port in range(base, base + count):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(s)
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return port
        return None
    finally:
        for s in socks:
            s.close()


def free_port_run(count: int) -> int:
    """A base port with `count` consecutive free UDP ports on 127.0.0.1.

    Picks go one after another through this process's share of the range (from a random start),
    not at random: two picks of one test are both unbound until its vehicles start, so random
    ones could overlap each other (port already in use, seen in the suite)."""
    low, high = _this_workers_share(LOWEST_PORT, _below_the_ephemeral_range())
    share = (low, high)
    base = _cursors.get(share)
    if base is None:
        base = random.Random().randrange(low, high - count)
    for _ in range(200):
        if base + count > high:
            base = low
        taken = _bindable(base, count)
        if taken is None:
            _cursors[share] = base + count
            return base
        base = taken + 1
    raise RuntimeError("no free UDP port range on 127.0.0.1")


def free_tcp_port() -> int:
    """A TCP port free on 127.0.0.1 now (a zenoh endpoint's)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
