"""COMMAND_LONG with timeout and retry in Clock time, and the typed vehicle errors."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from gcs.mavlink import ids


def command_name(command: int) -> str:
    return f"{ids.COMMAND_NAMES.get(command, 'MAV_CMD')} ({command})"


_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
_AUTO = {2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}


def px4_mode_name(main_mode: int, sub_mode: int) -> str:
    name = _MAIN.get(main_mode, f"mode {main_mode}")
    return f"{name}_{_AUTO.get(sub_mode, sub_mode)}" if main_mode == 4 else name


class VehicleError(Exception):
    """Base of the errors a vehicle's state machine ends in; each names the vehicle."""

    def __init__(self, vehicle: str, message: str) -> None:
        super().__init__(f"vehicle {vehicle}: {message}")
        self.vehicle = vehicle


class CommandRefused(VehicleError):
    def __init__(self, vehicle: str, command: int, result: int) -> None:
        result_name = ids.MAV_RESULT_NAMES.get(result, str(result))
        super().__init__(vehicle, f"{command_name(command)} refused: {result_name}")
        self.command = command
        self.result = result


class CommandTimeout(VehicleError):
    def __init__(self, vehicle: str, command: int, tries: int, timeout_s: float) -> None:
        super().__init__(vehicle, f"{command_name(command)} not acknowledged after {tries} x {timeout_s:g} s")
        self.command = command


class VehicleLost(VehicleError):
    def __init__(self, vehicle: str, silent_s: float) -> None:
        super().__init__(vehicle, f"lost: no frame for {silent_s:.1f} s")
        self.silent_s = silent_s


class VehicleUnseen(VehicleError):
    """Never heard from (no HEARTBEAT since the flight began): there is nothing to land."""

    def __init__(self, vehicle: str, waited_s: float) -> None:
        super().__init__(vehicle, f"never heard: no heartbeat in {waited_s:.1f} s")
        self.waited_s = waited_s


class AutopilotTookOver(VehicleLost):
    """Out of OFFBOARD while we fly it: a failsafe (PX4 without RC: offboard loss -> AUTO_RTL)
    or a pilot has the vehicle. Lost to the formation, left to its autopilot."""

    def __init__(self, vehicle: str, main_mode: int, sub_mode: int) -> None:
        mode = px4_mode_name(main_mode, sub_mode)
        VehicleError.__init__(self, vehicle, f"lost: the autopilot took over ({mode})")
        self.silent_s = 0.0
        self.main_mode, self.sub_mode = main_mode, sub_mode


class PhaseTimeout(VehicleError):
    def __init__(self, vehicle: str, phase: str, timeout_s: float, waiting_for: str) -> None:
        super().__init__(vehicle, f"{phase} timed out after {timeout_s:g} s waiting for {waiting_for}")
        self.phase = phase


@dataclass(frozen=True)
class CommandPolicy:
    tries: int = 3
    timeout_s: float = 1.0


class CommandStep(Enum):
    WAIT = "wait"
    RESEND = "resend"
    ACCEPTED = "accepted"


class PendingCommand:
    """One command in flight. Driven by ACKs (`on_ack`) and ticks (`step`); never sleeps."""

    def __init__(self, vehicle: str, command: int, params: tuple[float, ...], policy: CommandPolicy) -> None:
        self.vehicle = vehicle
        self.command = command
        self.params = params
        self._policy = policy
        self.tries = 0  # also the COMMAND_LONG confirmation of the next send
        self._deadline_s = float("-inf")
        self._result: int | None = None

    def sent(self, now_s: float) -> int:
        """Record a (re)transmission now; returns the confirmation value to put in it."""
        confirmation = self.tries
        self.tries += 1
        self._deadline_s = now_s + self._policy.timeout_s
        return confirmation

    def on_ack(self, result: int, now_s: float) -> None:
        if result == ids.MAV_RESULT_IN_PROGRESS:
            self._deadline_s = now_s + self._policy.timeout_s  # alive: give it another period
        else:
            self._result = result

    def step(self, now_s: float) -> CommandStep:
        """Raises CommandRefused / CommandTimeout; RESEND means call `sent` and send again."""
        if self._result == ids.MAV_RESULT_ACCEPTED:
            return CommandStep.ACCEPTED
        if self._result is not None:
            raise CommandRefused(self.vehicle, self.command, self._result)
        if now_s < self._deadline_s:
            return CommandStep.WAIT
        if self.tries >= self._policy.tries:
            raise CommandTimeout(self.vehicle, self.command, self.tries, self._policy.timeout_s)
        return CommandStep.RESEND
