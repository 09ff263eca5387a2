"""A scripted lockstep client (docs/lockstep.md) on raw sockets: deterministic by construction.

For every vehicle it records every datagram received, and at each period request it first runs
the script for that simulated time, then answers the TIMESYNC request.
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

GCS_SYSID, GCS_COMPID = 245, 190
# script(vehicle index, simulated time in s) -> messages to send before answering.
Script = Callable[[int, float], list[mavlink.MAVLink_message]]


class LockstepClient:
    def __init__(self, base_port: int, n_vehicles: int, script: Script, answer: bool = True):
        self.script = script
        self.answer = answer
        self.socks = []
        for i in range(n_vehicles):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
            sock.bind(("127.0.0.1", base_port + i))
            self.socks.append(sock)
        self.peers: list[tuple[str, int] | None] = [None] * n_vehicles
        self.received: list[list[bytes]] = [[] for _ in range(n_vehicles)]
        self.periods_answered = 0
        self._held: list[int | None] = [None] * n_vehicles
        self._parsers = [mavlink.MAVLink(None) for _ in range(n_vehicles)]
        self._packer = mavlink.MAVLink(None, GCS_SYSID, GCS_COMPID)

    def close(self) -> None:
        for sock in self.socks:
            sock.close()

    def _send(self, i: int, msg: mavlink.MAVLink_message) -> None:
        peer = self.peers[i]
        assert peer is not None
        self.socks[i].sendto(msg.pack(self._packer), peer)

    def run_until(self, t_end_s: float, wall_timeout_s: float = 30.0,
                  vehicles: list[int] | None = None) -> None:
        """Serve every vehicle (or those listed) until each has asked for the period ending at
        t_end_s; the others' datagrams are read and dropped."""
        deadline = time.monotonic() + wall_timeout_s
        wanted = range(len(self.socks)) if vehicles is None else vehicles
        done = [i not in wanted for i in range(len(self.socks))]
        for i in wanted:  # the request we stopped at last time: answer it now
            held, self._held[i] = self._held[i], None
            if held is not None:
                done[i] = self._on_period(i, held, t_end_s)
        while not all(done):
            assert time.monotonic() < deadline, "lockstep client timed out"
            readable, _, _ = select.select(self.socks, [], [], 0.5)
            for sock in readable:
                i = self.socks.index(sock)
                data, peer = sock.recvfrom(65535)
                self.peers[i] = peer
                if done[i]:
                    continue
                self.received[i].append(data)
                for msg in self._parsers[i].parse_buffer(data) or []:
                    if msg.get_type() == "TIMESYNC" and msg.tc1 == 0:
                        done[i] = self._on_period(i, msg.ts1, t_end_s)

    def _on_period(self, i: int, ts1_ns: int, t_end_s: float) -> bool:
        t_s = ts1_ns / 1e9
        if t_s >= t_end_s:
            self._held[i] = ts1_ns  # the fleet holds here until we answer
            return True
        for msg in self.script(i, t_s):
            self._send(i, msg)
        if self.answer:
            self._send(i, mavlink.MAVLink_timesync_message(tc1=ts1_ns + 1, ts1=ts1_ns))
            self.periods_answered += 1
        return False
