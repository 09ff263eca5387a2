"""Which telemetry samples are news: the newest of each kind wins, whatever the arrival order.

Frames reach the vehicle layer in arrival order (`gcs.mavlink.channel`), so a
LOCAL_POSITION_NED sent before another can arrive after it (jitter, two routes) or twice
(duplication). Applied as it comes, the late one would move the vehicle back in time. So a
sample is judged by its own vehicle stamp (time_boot_ms, time_usec), per message type: it is
applied only if its stamp is newer than that of the newest sample of its type already
applied; an older one (late) or an equal one (a repeat) is dropped and counted as stale.

The rule for reboots: a reboot restarts the boot clock, so stamps go back by the old uptime.
A sample more than `REBOOT_STEP_BACK_S` older than the newest of its type, arriving when no
sample of its type has been applied for `REBOOT_SILENCE_S` of ground-station time, is taken as
a reboot: it is applied and becomes the newest. Reordering is milliseconds deep and happens
within a flowing stream, so it meets neither condition; a reboot meets both (the autopilot is
silent while it boots). Nothing is dropped for long when a reboot is missed: with a smaller
step back, only until the new stamps pass the old newest (< `REBOOT_STEP_BACK_S` of vehicle
time); after too short a silence, only until the silence is long enough, since it grows while
the samples are dropped. The same covers time_boot_ms wrapping after 49.7 days. Two
autopilots with one sysid on a link do not flip the vehicle between them: the one that falls
behind never has the silence.
"""

from __future__ import annotations

import enum

REBOOT_STEP_BACK_S = 2.0  # vehicle time: far beyond any reordering, far below an uptime
REBOOT_SILENCE_S = 1.0  # ground-station time: PX4 streams nothing for longer while it boots


class Verdict(enum.Enum):
    NEW = "new"  # newer than the newest of its type: apply
    STALE = "stale"  # not newer, not a reboot: drop
    REBOOT = "reboot"  # the vehicle's clock restarted: apply, it is the newest now


class SampleFreshness:
    """Newest applied stamp per message type of one vehicle; pure, cheap per sample."""

    def __init__(self) -> None:
        self._newest: dict[str, tuple[float, float]] = {}  # type -> (vehicle stamp s, applied at s)
        self.stale = 0
        self.reboots = 0

    def judge(self, msg_type: str, stamp_s: float, now_s: float) -> Verdict:
        """Whether the sample of `msg_type` stamped `stamp_s` (vehicle time), arriving at
        `now_s` (ground-station time), is applied; a NEW or REBOOT sample becomes the newest.
        The caller logs a reboot: it knows which vehicle this is."""
        newest = self._newest.get(msg_type)
        if newest is None or stamp_s > newest[0]:
            self._newest[msg_type] = (stamp_s, now_s)
            return Verdict.NEW
        newest_s, applied_s = newest
        if newest_s - stamp_s > REBOOT_STEP_BACK_S and now_s - applied_s >= REBOOT_SILENCE_S:
            self._newest[msg_type] = (stamp_s, now_s)
            self.reboots += 1
            return Verdict.REBOOT
        self.stale += 1
        return Verdict.STALE
