"""The client process of benchmark 6: offboard attitude setpoints to N vehicles, as fast as it can.

    python -m bench.setpoint_client --client gcs|mavsdk --base-port P --vehicles N --seconds S --out F

Vehicle i sends its API link to P + i (PX4 SITL style). The client first hears every vehicle,
then for S seconds sends each vehicle one SET_ATTITUDE_TARGET per round, round after round:
- `gcs`: our link, `gcs.mavlink.codec.Encoder.set_attitude_target` over a `MavlinkChannel` on
  a `UdpLink` per vehicle, yielding to the event loop after each round so telemetry is read;
- `mavsdk`: MAVSDK's offboard plugin (`OffboardAsync.set_attitude`) on one `Mavsdk` instance
  with one connection per vehicle, the calls of a round awaited together.
It writes how many setpoints it sent and in how long.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import time
from pathlib import Path

Q_LEVEL = (1.0, 0.0, 0.0, 0.0)
THRUST = 0.5


async def _gcs(base_port: int, n: int, seconds: float) -> tuple[int, float]:
    from gcs.clock import WallClock
    from gcs.mavlink.channel import MavlinkChannel
    from gcs.mavlink.codec import Encoder
    from gcs.mavlink.transport import UdpLink

    clock = WallClock()
    heard = [asyncio.Event() for _ in range(n)]
    channels, links = [], []
    for i in range(n):
        link = await UdpLink.open(f"udpin://127.0.0.1:{base_port + i}")
        links.append(link)
        channels.append(MavlinkChannel(link, clock, on_frame=lambda _f, e=heard[i]: e.set()))
    await asyncio.wait_for(asyncio.gather(*(e.wait() for e in heard)), 30)
    encoders = [Encoder() for _ in range(n)]
    sent, start = 0, time.perf_counter()
    try:
        while (elapsed := time.perf_counter() - start) < seconds:
            ms = int(elapsed * 1000)
            for i in range(n):
                channels[i].send(encoders[i].set_attitude_target(ms, i + 1, Q_LEVEL, THRUST))
            sent += n
            await asyncio.sleep(0)
        return sent, time.perf_counter() - start
    finally:
        for channel in channels:
            channel.close()


async def _mavsdk(base_port: int, n: int, seconds: float) -> tuple[int, float]:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        for i in range(n):
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{base_port + i}")
        deadline = time.monotonic() + 30
        while len(await mavsdk.get_systems()) < n:
            if time.monotonic() > deadline:
                raise RuntimeError("MAVSDK did not discover every vehicle")
            await asyncio.sleep(0.05)
        offboards = [OffboardAsync(s) for s in await mavsdk.get_systems()]
        attitude = Attitude(0.0, 0.0, 0.0, THRUST)
        sent, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            await asyncio.gather(*(off.set_attitude(attitude) for off in offboards))
            sent += n
        return sent, time.perf_counter() - start
    finally:
        mavsdk.destroy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--client", choices=("gcs", "mavsdk"), required=True)
    parser.add_argument("--base-port", type=int, required=True)
    parser.add_argument("--vehicles", type=int, required=True)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    run = _gcs if args.client == "gcs" else _mavsdk
    sent, wall = asyncio.run(run(args.base_port, args.vehicles, args.seconds))
    args.out.write_text(json.dumps({"sent": sent, "wall_s": wall}) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
