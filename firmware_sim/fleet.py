"""The simulated fleet as an asyncio library: `async with Fleet(config) as fleet: ...`.

One task runs the simulation: per period (lockstep_period_ms) it steps the physics, runs the
50 Hz control tick, emits the streams due on simulated time, then either waits for the lockstep
clients (docs/lockstep.md) or paces itself against the wall clock at `speed`.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import dataclass

import numpy as np

from firmware_sim.autopilot.estimator_errors import TiltError
from firmware_sim.autopilot.fleet_control import ControllerGains, FleetController
from firmware_sim.autopilot.modes import FlightMode
from firmware_sim.autopilot.requests import MOTORS_OFF
from firmware_sim.clock import LockstepCoordinator, Pacer, SimClock, WallClock
from firmware_sim.config import FleetConfig
from firmware_sim.counters import VehicleCounters, counters_of
from firmware_sim.physics import FleetState, PhysicalParams, make_physics
from firmware_sim.physics.actuators import ActuatorDynamics
from firmware_sim.vehicle import SimVehicle

log = logging.getLogger(__name__)
CONTROL_TICK_US = 20_000  # PX4's position controller runs at about 50 Hz


@dataclass(frozen=True)
class VehicleTruth:
    """Ground truth of one vehicle, in the common local NED frame (origin: shared home)."""

    sysid: int
    pos_ned_m: tuple[float, float, float]
    vel_ned_m_s: tuple[float, float, float]
    q_body_to_ned: tuple[float, float, float, float]
    armed: bool
    mode: FlightMode
    landed: bool
    alive: bool


async def _compiled_physics_ready() -> None:
    """Compile (or load from numba's cache) the physics kernel off the event loop, before the
    clock starts: compiled at the first step instead, it would stall the flight for seconds."""
    from firmware_sim.physics.compiled import warm_up

    seconds = await asyncio.to_thread(warm_up)
    log.log(logging.INFO if seconds > 1.0 else logging.DEBUG, "compiled physics ready in %.2f s", seconds)


def control_steps(step_us: int, period_us: int) -> int:
    """Physics steps per control tick: as close to 50 Hz as possible while dividing the period,
    so a lockstep client's setpoints always take effect at the start of the next period."""
    steps_per_period = period_us // step_us
    best = 1
    for steps in range(1, steps_per_period + 1):
        if steps_per_period % steps == 0 and steps * step_us <= CONTROL_TICK_US:
            best = steps
    return best


def _initial_arrays(config: FleetConfig) -> tuple[FleetState, PhysicalParams, ControllerGains]:
    v = config.vehicles
    n = len(v)
    state = FleetState.at_rest(
        np.array([c.spawn_ned_m for c in v], float), np.array([c.spawn_yaw_rad for c in v])
    )
    physical = PhysicalParams(
        mass_kg=np.zeros(n),
        drag_n_s_m=np.zeros(n),
        hover_thrust=np.full(n, 0.5),
        attitude_tau_s=np.full(n, 0.08),
        att_p=np.zeros((n, 3)),
        max_rate_rad_s=np.zeros((n, 3)),
        wind_ned_m_s=np.zeros((n, 3)),
        paper_disturbance=np.zeros(n, bool),
    )
    gains = ControllerGains(np.full(n, 0.5), np.zeros(n), np.zeros(n))
    return state, physical, gains  # the vehicles' boot parameters fill the rows


class Fleet:
    def __init__(self, config: FleetConfig, wall_clock: WallClock = time.monotonic):
        self.config = config
        clock = config.clock
        self.state, physical, self._gains = _initial_arrays(config)
        self.lockstep = LockstepCoordinator(clock.lockstep_timeout_ms / 1000)
        self.clock = SimClock()
        self.vehicles = [
            SimVehicle(
                i,
                config,
                self.state,
                physical,
                self._gains,
                self.clock,
                self.lockstep.on_response,
                self._wake_emission,
            )
            for i in range(len(config.vehicles))
        ]
        first_order = np.array([c.attitude_model == "first_order" for c in config.vehicles])
        self.physics = make_physics(config.physics, self.state, physical, first_order)
        delays = np.array([c.att_delay_s for c in config.vehicles])
        lags = np.array([c.motor_tau_s for c in config.vehicles])
        tilt = TiltError(config.seed, np.array([c.tilt_error_deg for c in config.vehicles]))
        step_s = clock.physics_step_us / 1e6
        self.actuators = ActuatorDynamics(len(config.vehicles), step_s, delays, lags, tilt)
        for vehicle in self.vehicles:  # its estimator believes the attitude asked for: no tilt error
            vehicle.tilt_error = self.actuators.tilt_of
        self._controller = FleetController(len(self.vehicles))
        self._pacer = Pacer(clock.speed, wall_clock)
        self._waiters: list[tuple[int, asyncio.Future[None]]] = []
        self._task: asyncio.Task[None] | None = None
        self._next_emission_us = 0

    # ---- lifecycle ---------------------------------------------------------------------------
    async def __aenter__(self) -> Fleet:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    async def start(self) -> None:
        try:
            for vehicle in self.vehicles:
                await vehicle.open()
        except OSError:
            self._close_links()
            raise
        if self.config.physics == "compiled":
            await _compiled_physics_ready()
        self._pacer.rebase(self.sim_time_us)
        self._task = asyncio.create_task(self._run(), name="firmware_sim.fleet")
        self._task.add_done_callback(self._on_loop_end)

    def _on_loop_end(self, task: asyncio.Task[None]) -> None:
        """A crashed simulation must not leave wait_sim_time() callers hanging."""
        if task.cancelled() or task.exception() is None:
            return
        log.error("simulation loop crashed", exc_info=task.exception())
        for _, fut in self._waiters:
            if not fut.done():
                fut.set_exception(RuntimeError("firmware_sim fleet loop crashed"))
        self._waiters = []

    async def stop(self) -> None:
        """Stop the loop and close every socket; re-raises a crash of the loop."""
        task, self._task = self._task, None
        try:
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await task
        finally:
            self._close_links()

    def _close_links(self) -> None:
        for vehicle in self.vehicles:
            vehicle.close()
        for _, fut in self._waiters:
            fut.cancel()

    async def run_forever(self) -> None:
        assert self._task is not None, "start() first"
        await self._task

    # ---- accessors ---------------------------------------------------------------------------
    @property
    def sim_time_us(self) -> int:
        return self.clock.now_us

    @sim_time_us.setter
    def sim_time_us(self, value: int) -> None:
        self.clock.now_us = value

    @property
    def sim_time_s(self) -> float:
        return self.clock.now_s

    def truth(self, index: int) -> VehicleTruth:
        v = self.vehicles[index]
        s = self.state
        return VehicleTruth(
            v.sysid,
            tuple(s.pos_ned_m[index].tolist()),
            tuple(s.vel_ned_m_s[index].tolist()),
            tuple(s.q_body_to_ned[index].tolist()),
            v.commander.armed,
            v.commander.mode,
            v.commander.landed,
            v.alive,
        )

    def counters(self, index: int) -> VehicleCounters:
        return counters_of(self.vehicles[index])

    def api_address(self, index: int) -> tuple[str, int]:
        """Where vehicle `index`'s API link listens (its bound local address)."""
        return self.vehicles[index].api_link.local

    def kill(self, index: int) -> None:
        """Simulated power loss of one vehicle: silent on every link, motors off."""
        self.vehicles[index].kill()
        self.lockstep.leave(index)

    async def wait_sim_time(self, t_s: float) -> None:
        """Return once simulated time has reached t_s."""
        target_us = round(t_s * 1e6)
        if self.sim_time_us >= target_us:
            return
        if self._task is None or self._task.done():
            raise RuntimeError("firmware_sim fleet is not running (stopped or crashed)")
        fut: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._waiters.append((target_us, fut))
        await fut

    # ---- the simulation loop ------------------------------------------------------------------
    async def _run(self) -> None:
        clock = self.config.clock
        step_us, period_us = clock.physics_step_us, clock.lockstep_period_ms * 1000
        control_every = control_steps(step_us, period_us)
        lockstep = clock.mode == "lockstep"
        steps = 0
        if lockstep and clock.lockstep_hold_at_start:
            await self._hold_for_clients()
        for vehicle in self.vehicles:
            vehicle.emit_streams(self.sim_time_us)
        while True:
            period_end = self.sim_time_us + period_us
            while self.sim_time_us < period_end:
                if steps % control_every == 0:
                    self._control_tick(step_us * control_every / 1e6)
                airframe = self.actuators.step(self._controller.commands, self.sim_time_us / 1e6)
                self.physics.step(airframe, self.sim_time_us / 1e6, step_us / 1e6)
                steps += 1
                self.sim_time_us += step_us
                self._emit_due()
            self._wake_waiters()
            if lockstep and await self._lockstep_wait():
                self._pacer.rebase(self.sim_time_us)
                await asyncio.sleep(0)
            else:
                await self._pacer.wait_until(self.sim_time_us)

    def _wake_emission(self) -> None:
        self._next_emission_us = 0

    def _emit_due(self) -> None:
        # Streams share their phase, so most steps have nothing due for anyone: one check.
        if self.sim_time_us < self._next_emission_us:
            return
        for vehicle in self.vehicles:
            vehicle.emit_streams(self.sim_time_us)
        self._next_emission_us = min(v.next_emission_us for v in self.vehicles)

    def _control_tick(self, dt_s: float) -> None:
        now = self.sim_time_us
        requests = []
        for vehicle in self.vehicles:
            alive = vehicle.alive
            requests.append(vehicle.commander.update(now, vehicle.view()) if alive else MOTORS_OFF)
        commands = self._controller.update(requests, self.state, self._gains, dt_s)
        for vehicle, thrust in zip(self.vehicles, commands.thrust_sp.tolist(), strict=True):
            vehicle.commander.record_thrust(thrust)

    async def _hold_for_clients(self) -> None:
        """Ask at t = 0 until every live vehicle's client has answered (docs/lockstep.md): a
        request can be lost while the client is still binding its socket, so it is repeated,
        every lockstep timeout, to those that have not answered."""
        log.info("lockstep: holding at t = 0 until every vehicle's client answers")
        self.lockstep.begin_period(0)
        while True:
            silent = {v.index for v in self.vehicles if v.alive} - self.lockstep.answered
            if not silent:
                return
            for index in sorted(silent):
                self.vehicles[index].request_lockstep(0)
            await self.lockstep.gather(silent, self.lockstep.timeout_s)

    async def _lockstep_wait(self) -> bool:
        self.lockstep.begin_period(self.sim_time_us * 1000)
        for vehicle in self.vehicles:
            if vehicle.alive:
                vehicle.request_lockstep(self.sim_time_us)
        return await self.lockstep.wait()

    def _wake_waiters(self) -> None:
        keep = []
        for target_us, fut in self._waiters:
            if target_us <= self.sim_time_us:
                if not fut.done():
                    fut.set_result(None)
            else:
                keep.append((target_us, fut))
        self._waiters = keep
