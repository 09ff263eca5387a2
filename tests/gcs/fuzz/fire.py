"""Sends hostile datagrams at a flight's ground-station ports: `python fire.py BASE N COUNT RATE
KEYHEX SEED` sends COUNT datagrams round-robin to ports BASE..BASE+N-1 at about RATE per
second, from one socket (a stranger's address), then prints how many it sent."""

from __future__ import annotations

import contextlib
import random
import socket
import sys
import time

from fuzz_frames import hostile_datagram


def main() -> None:
    base, n, count, rate = (int(a) for a in sys.argv[1:5])
    wrong_key, rng = bytes.fromhex(sys.argv[5]), random.Random(int(sys.argv[6]))
    batch = max(rate // 100, 1)
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        start = time.monotonic()
        while sent < count:
            for _ in range(min(batch, count - sent)):
                i = sent % n
                # OSError: ICMP port unreachable from an earlier datagram; this one is sent all the same
                with contextlib.suppress(OSError):
                    sock.sendto(hostile_datagram(rng, i + 1, wrong_key), ("127.0.0.1", base + i))
                sent += 1
            time.sleep(max(start + sent / rate - time.monotonic(), 0.0))
    print(sent)


if __name__ == "__main__":
    main()
