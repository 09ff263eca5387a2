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


def free_port_run(count: int) -> int:
    """A base port with `count` consecutive free UDP ports on 127.0.0.1."""
    rng = random.Random()
    low, high = _this_workers_share(LOWEST_PORT, _below_the_ephemeral_range())
    for _ in range(200):
        base = rng.randrange(low, high - count)
        socks = []
        try:
            for port in range(base, base + count):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", port))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no free UDP port range on 127.0.0.1")


def free_tcp_port() -> int:
    """A TCP port free on 127.0.0.1 now (a zenoh endpoint's)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
