"""A vehicle link with MAVLink 2 signing (`mavframe.signing`): a stage around any `Link`.

Every frame sent is signed; every datagram received goes through the link's signing gate, which
hands on only what is signed with the key and fresh (or unsigned and allowed: RADIO_STATUS), and
counts the rest per kind. The ground station signs as link id `GCS_LINK_ID` on every vehicle
link (the streams a vehicle tells apart are (link id, our sysid, our compid), one per vehicle's
own link). Whatever reads the link above it (channel, recorder) sees only accepted frames.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from gcs.mavlink.transport import Link, Receiver
from mavframe.signing import Signing, SigningGate

log = logging.getLogger(__name__)
GCS_LINK_ID = 0


class SignedLink:
    def __init__(
        self, link: Link, key: bytes, name: str, now_unix_s: Callable[[], float] = time.time
    ) -> None:  # fmt: skip
        self._link = link
        self.gate = SigningGate(Signing(key, GCS_LINK_ID, now_unix_s), name, log)
        self._receiver: Receiver | None = None

    def send(self, data: bytes) -> None:
        self._link.send(self.gate.outbound(data))

    def set_receiver(self, receiver: Receiver | None) -> None:
        self._receiver = receiver
        self._link.set_receiver(None if receiver is None else self._on_datagram)

    def close(self) -> None:
        self._link.close()

    def _on_datagram(self, data: bytes) -> bool | None:
        accepted = self.gate.inbound(data)
        if accepted is None:
            return False  # nothing signed with the key in it: not an address to answer
        return None if self._receiver is None else self._receiver(accepted)
