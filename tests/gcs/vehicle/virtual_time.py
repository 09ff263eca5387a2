"""asyncio on virtual time, for tests whose links are in memory (`FakeLink`): with nothing ready
to run, the loop jumps to its next timer instead of sleeping, so a test of wall-clock rules
(waits, timeouts, periods) measures them exactly, however loaded the machine is."""

from __future__ import annotations

import asyncio
import selectors
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


class _JumpingSelector(selectors.DefaultSelector):
    """Never waits: what would have been slept is added to the loop's virtual time."""

    def __init__(self) -> None:
        super().__init__()
        self.loop: VirtualTimeLoop | None = None

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        ready = super().select(0)
        if not ready and self.loop is not None:
            if timeout is None:
                raise RuntimeError("virtual time: nothing scheduled and nothing to wait for")
            self.loop.virtual_s += timeout
        return ready


class VirtualTimeLoop(asyncio.SelectorEventLoop):
    def __init__(self) -> None:
        selector = _JumpingSelector()
        super().__init__(selector)
        self.virtual_s = 0.0
        selector.loop = self

    def time(self) -> float:
        return self.virtual_s


class LoopClock:
    """The `gcs.clock.Clock` of code on the running loop: its (virtual) time."""

    def now_s(self) -> float:
        return asyncio.get_running_loop().time()


def run_on_virtual_time(main: Coroutine[Any, Any, T]) -> T:
    with asyncio.Runner(loop_factory=VirtualTimeLoop) as runner:
        return runner.run(main)
