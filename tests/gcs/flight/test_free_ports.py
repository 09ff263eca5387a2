"""Port picks for tests and benchmarks: never overlapping one another, never a bound port, and
each pytest-xdist worker in a share of the range of its own."""

from __future__ import annotations

import itertools
import socket

from gcs.flight import free_ports


def test_picks_in_one_process_never_overlap_and_skip_bound_ports() -> None:
    first = free_ports.free_port_run(11)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as held:
        held.bind(("127.0.0.1", first + 11 + 3))  # inside where the next pick would go
        picks = [free_ports.free_port_run(11) for _ in range(20)]
    ports = [p for base in [first, *picks] for p in range(base, base + 11)]
    assert len(ports) == len(set(ports))
    assert first + 11 + 3 not in ports


def test_each_xdist_worker_has_a_share_of_its_own(monkeypatch) -> None:
    shares = []
    for worker in ("gw0", "gw1", "gw2"):
        monkeypatch.setenv("PYTEST_XDIST_WORKER", worker)
        monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "3")
        shares.append(free_ports._this_workers_share(20000, 32768))
    assert shares[0][0] == 20000 and shares[-1][1] <= 32768
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(shares))
    monkeypatch.delenv("PYTEST_XDIST_WORKER")
    assert free_ports._this_workers_share(20000, 32768) == (20000, 32768)
