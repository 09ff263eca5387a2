"""Free loopback ports (UDP ranges, a TCP port), for tests and benchmarks that must not use the defaults."""

from __future__ import annotations

import random
import socket
from pathlib import Path


def _below_the_ephemeral_range() -> int:
    """Where the kernel's own port choices start (Linux: 32768): a run picked below it cannot be
    taken between the check and the bind by a socket the kernel gives a port to (a client's
    UDP or TCP socket), only by another test's pick."""
    try:
        low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        low = 32768
    return max(low, 24000)


def free_port_run(count: int) -> int:
    """A base port with `count` consecutive free UDP ports on 127.0.0.1."""
    rng = random.Random()
    top = _below_the_ephemeral_range()
    for _ in range(200):
        base = rng.randrange(20000, top - count)  # above PX4 SITL's own ports (14540-18600)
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
