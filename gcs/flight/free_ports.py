"""Free loopback ports (UDP ranges, a TCP port), for tests and benchmarks that must not use the defaults."""

from __future__ import annotations

import random
import socket


def free_port_run(count: int) -> int:
    """A base port with `count` consecutive free UDP ports on 127.0.0.1."""
    rng = random.Random()
    for _ in range(200):
        base = rng.randrange(30000, 60000 - count)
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
