"""Simulated time: wall-clock pacing at a speed factor, and the lockstep coordinator."""

from firmware_sim.clock.lockstep import LockstepCoordinator
from firmware_sim.clock.pacing import Pacer, WallClock
from firmware_sim.clock.sim_clock import SimClock

__all__ = ["LockstepCoordinator", "Pacer", "SimClock", "WallClock"]
