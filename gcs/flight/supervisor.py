"""`gcs fly --distributed`: a zenoh router, the fleet, one `gcs agent` process per aircraft.

The supervisor flies nothing itself. It starts the router (in this process), the vehicles (the
mock fleet in this process, as `gcs fly` does) and one agent process per aircraft, each
connected to its vehicle's MAVLink link and to the router, and drives the fleet's phases over
the bus (`gcs.bus.supervision`): once every agent reports its own pre-flight checks passed, it
orders all to arm; once every one holds its start point, it orders go with the agreed start
instant; the agents land by themselves when the mission time is up. Each order is one query to
every agent, answered by each (acknowledged, or refused with why), retried, and a fleet that
does not answer is landed. `gcs ctl` commands reach the supervisor (the router listens on the
ctl endpoint) and are passed to every agent. At the end the agents' recordings are merged into
one flight record (`gcs.record.merge`) and judged as `gcs fly` judges a flight.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from gcs.bus.operator_channel import CommandServer
from gcs.bus.router import ZenohRouter
from gcs.bus.secure_config import SUPERVISOR_CN
from gcs.bus.supervision import AgentStatus, OrderAck, StatusBoard, ask_all
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.flight.agent_files import group_name, part_file
from gcs.flight.agreed_instants import FleetWord, WordSchedule
from gcs.flight.operator import Ack, OperatorInbox
from gcs.flight.result import lockstep_timeouts_note
from gcs.flight.runner import FlyOptions, autopilots_for, fleet_plan
from gcs.vehicle.config import LANDING_OR_DOWN

# The mock's lockstep waits this long for an agent's answers before it steps on: long enough for
# agent processes on a loaded 2-core machine (at 500 ms the group and per-aircraft flights of a
# busy suite stopped being equal), short enough that a killed agent's vehicle leaves the
# lockstep in seconds (after three misses).
AGENTS_LOCKSTEP_TIMEOUT_MS = 2000

log = logging.getLogger(__name__)
ORDER_TRIES = 3
ORDER_TIMEOUT_S = 2.0
POLL_S = 0.02
START_LEAD_S = 1.0  # real time (s): the go's lead (lockstep: gcs.flight.agreed_instants.LEAD_S)
GONE = ("failed", "lost", "unseen")
TERMINAL = ("done", *GONE)
LANDED = tuple(p.value for p in LANDING_OR_DOWN)  # not ready again: the mission would wait for ever


@dataclass
class AgentProcess:
    """An agent the supervisor started: it has ended when its process has."""

    name: str
    proc: asyncio.subprocess.Process
    record: Path
    summary: Path
    log: Path | None
    reported_exit: bool = False

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def exit_code(self) -> int | None:
        return self.proc.returncode

    @property
    def ended(self) -> bool:
        return self.proc.returncode is not None

    def observe(self, status: AgentStatus | None) -> None:
        return None


@dataclass
class RemoteAgent:
    """An agent someone else started (`gcs supervise`): it has ended when it reports its
    aircraft down for good, or has said nothing for `gone_after_s` (never started, or its
    computer died); its exit code is not known here. Its files are NAME.mcap and NAME.json in
    `agents_dir`, or a group agent's (`l0+f1.mcap`) that holds it."""

    name: str
    agents_dir: Path
    gone_after_s: float = 60.0
    log: Path | None = None
    reported_exit: bool = False
    pid: int = 0
    exit_code: int | None = None
    ended: bool = False
    _heard_s: float = field(default_factory=time.monotonic)
    _last: AgentStatus | None = None

    @property
    def record(self) -> Path:
        return part_file(self.agents_dir, self.name, ".mcap")

    @property
    def summary(self) -> Path:
        return part_file(self.agents_dir, self.name, ".json")

    def observe(self, status: AgentStatus | None) -> None:
        now = time.monotonic()
        if status is not None and status is not self._last:
            self._last, self._heard_s, self.pid = status, now, status.pid
        terminal = self._last is not None and self._last.phase in TERMINAL
        self.ended = terminal or now - self._heard_s > self.gone_after_s


@dataclass
class SupervisorRun:
    """What the supervisor saw: the agents, every order and its acknowledgements, its events."""

    agents: list[AgentProcess] | list[RemoteAgent]
    orders: list[tuple[float, str, dict[str, OrderAck]]] = field(default_factory=list)
    events: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0
    lockstep_timeouts: int | None = None  # the built-in fleet's (gcs.flight.result.FlightResult)

    def note(self, text: str, level: int = logging.WARNING) -> None:
        log.log(level, "%s", text)
        self.events.append(text)


@dataclass(frozen=True)
class AgentLaunch:
    """How each agent is started: the CLI arguments it shares (mission, law, flags)."""

    mission_ref: str
    shared_args: tuple[str, ...]
    work_dir: Path
    router: str  # the router's endpoint, as the agents connect to it
    verbose: bool = False
    kill_at_s: dict[str, float] = field(default_factory=dict)  # tests: SIGKILL this agent at mission time
    router_outage: tuple[float, float] | None = None  # tests: the router down at mission time, for s
    # a secured bus: router.json5, supervisor.json5 and NAME.json5 per aircraft (gcs bus-config)
    zenoh_config_dir: Path | None = None
    aircraft_per_agent: int = 1  # > 1: agents that fly a group each, in mission order

    def zenoh_config(self, role: str) -> Path | None:
        return None if self.zenoh_config_dir is None else self.zenoh_config_dir / f"{role}.json5"


async def supervise(
    opts: FlyOptions,
    launch: AgentLaunch,
    stop: asyncio.Event,
    progress=None,  # type: ignore[no-untyped-def]
) -> SupervisorRun:
    """Fly `opts.mission` with one agent process per aircraft; returns once all have ended."""
    mission = opts.mission
    plan = fleet_plan(opts)  # spawn points as `gcs fly`'s
    wall0 = time.perf_counter()
    async with contextlib.AsyncExitStack() as stack:
        router_config = launch.zenoh_config("router")
        router = stack.enter_context(ZenohRouter(listen=[launch.router], config_file=router_config))
        bus = BusConfig(
            prefix=(opts.bus or BusConfig()).prefix,
            mode="client",
            listen=(),
            connect=(launch.router,),
            config_file=launch.zenoh_config(SUPERVISOR_CN),
        )
        session = ZenohSession(bus)
        stack.callback(session.close)
        board = StatusBoard().listen(session.zenoh, bus.prefix)
        stack.callback(board.close)
        inbox = opts.operator or OperatorInbox()
        stack.callback(CommandServer(session, mission.name, inbox).close)
        mock = autopilots_for(dataclasses.replace(opts, connect=()), plan, AGENTS_LOCKSTEP_TIMEOUT_MS)
        fleet = await stack.enter_async_context(mock)
        launch.work_dir.mkdir(parents=True, exist_ok=True)
        size = launch.aircraft_per_agent
        names, urls = [p.name for p in plan], list(fleet.urls)
        agents = [
            agent
            for at in range(0, len(names), size)
            for agent in await _start_agent(launch, names[at : at + size], urls[at : at + size])
        ]
        run = SupervisorRun(agents)
        stack.push_async_callback(_stop_agents, agents, run)
        faults = [_Killer(run, launch.kill_at_s).check]
        if launch.router_outage is not None:
            faults.append(_Outage(run, router, *launch.router_outage).check)

        def each_poll(st: dict[str, AgentStatus]) -> None:
            for check in faults:
                check(st)

        await _drive(run, board, session, bus.prefix, inbox, opts, stop, progress, each_poll)
        run.wall_time_s = time.perf_counter() - wall0
        run.lockstep_timeouts = getattr(fleet, "lockstep_timeouts", None)
        if note := lockstep_timeouts_note(run.lockstep_timeouts):
            run.note(note)
        return run


class _Outage:
    """Tests: the router closed at a mission time and opened again some wall seconds later."""

    def __init__(self, run: SupervisorRun, router: ZenohRouter, at_s: float, for_s: float) -> None:
        self._run, self._router, self._at_s, self._for_s = run, router, at_s, for_s
        self._down_since: float | None = None
        self._done = False

    def check(self, st: dict[str, AgentStatus]) -> None:
        if self._done:
            return
        if self._down_since is None:
            if any(
                s.mission_start_s is not None and s.t_s - s.mission_start_s >= self._at_s for s in st.values()
            ):
                self._run.note(f"router down at mission time {self._at_s:g} s for {self._for_s:g} s (test)")
                self._router.close()
                self._down_since = time.monotonic()
        elif time.monotonic() - self._down_since >= self._for_s:
            self._router.open()
            self._run.note("router up again (test)")
            self._done = True


class _Killer:
    """Tests: an agent's process killed (SIGKILL, by its PID) at a mission time, as a companion
    computer that dies in flight."""

    def __init__(self, run: SupervisorRun, kill_at_s: dict[str, float]) -> None:
        self._run, self._pending = run, dict(kill_at_s)

    def check(self, st: dict[str, AgentStatus]) -> None:
        for name, at in list(self._pending.items()):
            s = st.get(name)
            if s is not None and s.mission_start_s is not None and s.t_s - s.mission_start_s >= at:
                agent = next(a for a in self._run.agents if a.name == name)
                self._run.note(f"killing agent {name} (pid {agent.pid}) at mission time {at:g} s (test)")
                with contextlib.suppress(ProcessLookupError):
                    os.kill(agent.pid, signal.SIGKILL)
                del self._pending[name]


async def supervise_remote(
    opts: FlyOptions,
    router: str,
    agents_dir: Path,
    stop: asyncio.Event,
    progress=None,  # type: ignore[no-untyped-def]
) -> SupervisorRun:
    """Drive the phases of agents someone else started (on their companion computers), met at
    `router`; `agents_dir`: where their recordings and summaries are (NAME.mcap, NAME.json, or
    a group agent's l0+f1.mcap, l0+f1.json), if this machine sees them."""
    wall0 = time.perf_counter()
    given = opts.bus or BusConfig()
    prefix = given.prefix
    own = BusConfig(prefix=prefix, mode="client", listen=(), connect=(router,), config_file=given.config_file)
    with ZenohSession(own) as session:
        board = StatusBoard().listen(session.zenoh, prefix)
        inbox = opts.operator or OperatorInbox()
        server = CommandServer(session, opts.mission.name, inbox)
        try:
            names = opts.mission.agent_names
            silent_s = opts.discovery_timeout_s + 30.0  # as long as a start-up may take, and then some
            run = SupervisorRun(
                [RemoteAgent(n, agents_dir, silent_s) for n in names]
            )
            await _drive(run, board, session, prefix, inbox, opts, stop, progress)
        finally:
            server.close()
            board.close()
    run.wall_time_s = time.perf_counter() - wall0
    return run


async def _start_agent(launch: AgentLaunch, names: list[str], urls: list[str]) -> list[AgentProcess]:
    """One `gcs agent` process for these aircraft (one, or a group): an AgentProcess each."""
    group = group_name(names)
    record = launch.work_dir / f"{group}.mcap"
    summary = launch.work_dir / f"{group}.json"
    log_path = launch.work_dir / f"{group}.log"
    flies = [a for name, url in zip(names, urls, strict=True) for a in ("--aircraft", name, "--connect", url)]
    args = [
        sys.executable, "-m", "gcs.cli", "agent", *(["--verbose"] if launch.verbose else []),
        "--mission", launch.mission_ref, *flies,
        "--zenoh-connect", launch.router, "--record", str(record), "--summary-json", str(summary),
        *launch.shared_args,
    ]  # fmt: skip
    if (own_config := launch.zenoh_config(group)) is not None:
        args += ["--zenoh-config", str(own_config)]
    out = log_path.open("wb")
    try:
        proc = await asyncio.create_subprocess_exec(*args, stdout=out, stderr=asyncio.subprocess.STDOUT)
    finally:
        out.close()
    log.info("agent %s started, pid %d (log %s)", group, proc.pid, log_path)
    return [AgentProcess(name, proc, record, summary, log_path) for name in names]


async def _stop_agents(started: list[AgentProcess], run: SupervisorRun) -> None:
    """Whoever is still running at the end: SIGTERM (it lands its aircraft), then SIGKILL, by PID."""
    agents = list({a.pid: a for a in started}.values())  # a group's process once
    for a in agents:
        if a.proc.returncode is None:
            run.note(f"agent {a.name} (pid {a.proc.pid}) still running at the end: SIGTERM")
            with contextlib.suppress(ProcessLookupError):
                a.proc.send_signal(signal.SIGTERM)
    for a in agents:
        try:
            await asyncio.wait_for(a.proc.wait(), 15.0)
        except TimeoutError:
            run.note(f"agent {a.name} (pid {a.proc.pid}) did not stop: SIGKILL")
            with contextlib.suppress(ProcessLookupError):
                os.kill(a.proc.pid, signal.SIGKILL)
            await a.proc.wait()


class _Phases:
    """The fleet's phases as the supervisor drives them."""

    GATE, START, MISSION, LANDING = "gate", "start", "mission", "landing"


async def _drive(
    run: SupervisorRun, board: StatusBoard, session: ZenohSession, prefix: str, inbox: OperatorInbox,
    opts: FlyOptions, stop: asyncio.Event, progress, each_poll=None,  # type: ignore[no-untyped-def]
) -> None:  # fmt: skip
    names = [a.name for a in run.agents]
    stage = _Phases.GATE
    words = WordSchedule()
    started_s = time.monotonic()
    # every agent heard within the discovery timeout, after its process started (imports: ~2 s)
    heard_by_s = started_s + opts.discovery_timeout_s + 2.0 * len(names)
    duration = opts.mission.duration_s if opts.duration_s is None else opts.duration_s
    while not all(a.ended for a in run.agents):
        await asyncio.sleep(POLL_S)
        st = {n: s for n, s in board.snapshot().items() if n in names}
        word = FleetWord.from_statuses(st, tuple(names)) if opts.lockstep else None  # lockstep's instants
        for a in run.agents:
            a.observe(st.get(a.name))
        _report_exits(run, st)
        if each_poll is not None:
            each_poll(st)
        if progress is not None:
            progress(stage, st)
        if stop.is_set() and stage != _Phases.LANDING:
            run.note("stop requested: landing the fleet")
            await _order(run, session, prefix, {"order": "land"}, names)
            stage = _Phases.LANDING
        await _forward_operator(run, session, prefix, inbox, names)
        gone = [n for n, s in st.items() if s.phase in GONE]
        if stage == _Phases.GATE:
            if gone or any(s.gate == "closed" for s in st.values()) or _silent(run, st, names, heard_by_s):
                for s in st.values():
                    for line in s.failures:
                        run.note(line, logging.ERROR)
                run.note(f"before the mission: {', '.join(gone) or 'a pre-flight check'} failed: landing all")
                await _order(run, session, prefix, {"order": "land"}, names)
                stage = _Phases.LANDING
            elif len(st) == len(names) and all(s.gate in ("open", "off") for s in st.values()):
                acks = await _order(run, session, prefix, {"order": "arm", **_arm_instant(word)}, names)
                stage = _Phases.START if acks else _Phases.LANDING
            else:
                await _say_nothing_yet(run, session, prefix, word, names, words)
        elif stage == _Phases.START:
            why = why_no_start(st)
            if why is not None:
                run.note(f"before the mission: {why}: landing all")
                await _order(run, session, prefix, {"order": "land"}, names)
                stage = _Phases.LANDING
            elif len(st) == len(names) and all(s.phase == "ready" for s in st.values()):
                start_s = _start_instant(word)
                order = {"order": "go", "start_s": start_s, "clock": "sim" if opts.lockstep else "utc"}
                acks = await _order(run, session, prefix, order, names)
                stage = _Phases.MISSION if acks else _Phases.LANDING
                log.info(
                    "all %d aircraft at their start points: mission starts at %.2f s", len(names), start_s
                )
            else:
                await _say_nothing_yet(run, session, prefix, word, names, words)
        elif stage == _Phases.MISSION and time.monotonic() - started_s > 10 * (duration + 120):
            run.note("the mission has run ten times its length: landing all")
            await _order(run, session, prefix, {"order": "land"}, names)
            stage = _Phases.LANDING


def why_no_start(st: dict[str, AgentStatus]) -> str | None:
    """Between arming and the start, why the fleet lands instead of starting, or None. An
    aircraft landed by its agent (its battery, the fence) is never ready again: the mission is
    flown by the whole fleet or by none, as the gate arms all or none (as `gcs fly` in one
    process, `gcs.flight.loop`)."""
    gone = [n for n, s in st.items() if s.phase in GONE]
    landed = [n for n, s in st.items() if s.phase in LANDED]
    if gone:
        return f"{', '.join(gone)} failed"
    return f"{', '.join(landed)} landed" if landed else None


def _start_instant(word: FleetWord | None) -> float:
    """The agreed start (lockstep: on the fleet's simulated time, from the agents' ready times,
    gcs.flight.agreed_instants; real time: a little after now, UTC)."""
    if word is None:
        return time.time() + START_LEAD_S
    assert word.start_s is not None  # asked once every agent reported ready
    return word.start_s


def _arm_instant(word: FleetWord | None) -> dict[str, float]:
    """Lockstep: the instant to arm at and how far everyone was heard; real time: at once."""
    if word is None:
        return {}
    assert word.arm_at_s is not None  # asked once every gate reported open
    return {"at_s": word.arm_at_s, "as_of_s": word.as_of_s}


async def _say_nothing_yet(
    run: SupervisorRun, session: ZenohSession, prefix: str, word: FleetWord | None, names: list[str],
    words: WordSchedule,
) -> None:  # fmt: skip
    """Lockstep: how far everyone was heard, with nothing decided, so that no agent waits."""
    if word is not None and words.due(word):
        await _order(run, session, prefix, {"order": "as_of", "as_of_s": word.as_of_s}, names, book=False)


def _silent(run: SupervisorRun, st: dict[str, AgentStatus], names: list[str], heard_by_s: float) -> bool:
    missing = [n for n in names if n not in st]
    if missing and time.monotonic() > heard_by_s:
        run.note(f"no status from the agent(s) of {', '.join(missing)}", logging.ERROR)
        return True
    return False


def _report_exits(run: SupervisorRun, st: dict[str, AgentStatus]) -> None:
    for a in run.agents:
        if a.ended and not a.reported_exit:
            a.reported_exit = True
            phase = st[a.name].phase if a.name in st else "never reported"
            if a.exit_code not in (0, None) or phase != "done":
                run.note(f"agent {a.name} (pid {a.pid}) ended with exit code {a.exit_code}, "
                         f"its aircraft {phase} (log {a.log})", logging.ERROR)  # fmt: skip


async def _order(
    run: SupervisorRun, session: ZenohSession, prefix: str, order: dict[str, object], names: list[str],
    book: bool = True,
) -> dict[str, OrderAck]:  # fmt: skip
    """`order` to every agent still running, acknowledged by each; {} if some never answered.
    `book`: kept in the run's orders (lockstep's frequent as_of words are not)."""
    alive = {a.name for a in run.agents if not a.ended}
    want = [n for n in names if n in alive]
    acks: dict[str, OrderAck] = {}
    for _ in range(ORDER_TRIES):
        got = await asyncio.to_thread(ask_all, session.zenoh, prefix, order, ORDER_TIMEOUT_S)
        acks.update({n: a for n, a in got.items() if n in want})
        if all(n in acks for n in want):
            break
    if book:
        run.orders.append((time.monotonic(), str(order["order"]), acks))
    missing = [n for n in want if n not in acks]
    refused = [f"{n}: {a.detail}" for n, a in acks.items() if not a.accepted]
    if missing or refused:
        problems = ([f"no answer from {', '.join(missing)}"] if missing else []) + refused
        run.note(f"order {order['order']}: " + "; ".join(problems), logging.ERROR)
        if order["order"] not in ("land", "abort"):
            await _order(run, session, prefix, {"order": "land"}, names)
        return {}
    return acks


async def _forward_operator(
    run: SupervisorRun, session: ZenohSession, prefix: str, inbox: OperatorInbox, names: list[str]
) -> None:
    """`gcs ctl`'s commands, to every agent; the supervisor's answer says what they did."""
    for pending in inbox.take():
        acks = await _order(run, session, prefix, {"order": pending.text}, names)
        accepted = bool(acks) and all(a.accepted for a in acks.values())
        details = sorted({a.detail for a in acks.values()}) or ["not every agent answered"]
        pending.answer(Ack(pending.text, accepted, f"{len(acks)} agents: {'; '.join(details)}"))
