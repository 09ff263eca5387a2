"""Flight recording that costs the control loop almost nothing: the MCAP writer is a child process.

The loop appends a tuple per message to a list. `flush()` (once per control period, from
`FlightLog.period`) pickles the list every `SHIP_EVERY_S` and writes it to the writer process's
stdin without waiting: what the pipe does not take now stays queued here for the next flush.
The writer process (gcs/record/writer.py) builds the JSON, writes the MCAP and compresses it,
on another core, so none of that holds this interpreter's lock.

Not waiting means the buffer here is unbounded: if the writer falls behind, memory grows (with
a warning past `BACKLOG_WARN_BYTES`) rather than the loop slowing down; nothing is dropped.
`close()` (also on SIGINT/SIGTERM via the flight's `finally`) sends the rest and waits for the
writer to finish the file: summary section and index. If this process dies without closing
(SIGKILL), the writer sees its input end and finishes the file with everything it received:
only the last unshipped batch is lost. If the writer itself is killed, the file reads up to
its last complete 64 KiB chunk.
"""

from __future__ import annotations

import collections
import contextlib
import fcntl
import io
import logging
import os
import pickle
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Literal

from gcs.record.writer import BUILD, JSON, RAW

log = logging.getLogger(__name__)

# A decoded message for the writer: (topic, schema name, JSON schema, time_s, JSON-ready object).
JsonMessage = tuple[str, str, dict[str, Any], float, Any]

SHIP_EVERY_S = 0.05  # wall time between batches: a SIGKILL of the flight loses at most this much
SHIP_ITEMS = 4096  # or this many messages, for callers that never flush()
PIPE_BYTES = 1 << 20  # Linux's default limit for an unprivileged pipe; the default is 64 KiB
BACKLOG_WARN_BYTES = 64 << 20
CLOSE_PATIENCE_S = 2.0  # then close() says it is waiting for the writer to catch up
CLOSE_TIMEOUT_S = 600.0  # on a saturated machine the writer (lowest priority) can lag far behind
_CLOSE_FRAME = bytes(8)  # a zero-length frame


class RecordingError(RuntimeError):
    """The recording could not be completed (the writer process failed or died)."""


class FlightRecorder:
    def __init__(self, path: Path, metadata: dict[str, str], attachments: dict[str, str]) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as file:  # opened here, so a bad path fails here, in the caller
            self._proc = subprocess.Popen(
                [sys.executable, "-P", "-m", "gcs.record.writer", str(file.fileno()), str(path)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, pass_fds=(file.fileno(),),
                env=_child_env(),
                start_new_session=True,  # a terminal's Ctrl-C or hang-up is the flight's to handle
            )  # fmt: skip
        assert self._proc.stdin is not None
        self._fd = self._proc.stdin.fileno()
        with contextlib.suppress(OSError):  # a bigger pipe holds more while the writer starts up
            fcntl.fcntl(self._fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        os.set_blocking(self._fd, False)
        self._batch: list[tuple[Any, ...]] = []
        self._shipped_at = time.monotonic()
        self._pending: collections.deque[memoryview] = collections.deque()
        self._pending_bytes = 0
        self._warned_backlog = False
        self._writer_gone = False
        self._lost_items = 0  # not recorded because the writer was gone or they could not be pickled
        self._errors: list[str] = []
        self._counts: dict[str, int] = {}
        self._closed = False
        self._queue(_frame(pickle.dumps((metadata, attachments))))

    # --- called from the control loop (one thread): never blocks, a tuple and an append ----
    def raw(self, vehicle: str, direction: Literal["rx", "tx"], time_s: float, frame: bytes) -> None:
        self._batch.append((RAW, vehicle, direction, time_s, frame))
        if len(self._batch) >= SHIP_ITEMS:
            self._ship()

    def json(self, topic: str, schema_name: str, schema: dict[str, Any], time_s: float, obj: Any) -> None:
        self._batch.append((JSON, topic, schema_name, schema, time_s, obj))

    def submit(self, build: Callable[..., Iterable[JsonMessage]], *args: Any) -> None:
        """Run `build(*args)` in the writer process and write the JSON messages it returns.

        `build` and `args` cross to the writer by pickle: `build` must be a function defined at
        module level (not in `__main__`, not a lambda or closure), `args` plain values or
        instances of importable classes. Values must not change after they are submitted.
        """
        self._batch.append((BUILD, build, args))

    def flush(self) -> None:
        """Ship the batch if it is due, and hand the pipe what it takes of the backlog."""
        if self._batch and time.monotonic() - self._shipped_at >= SHIP_EVERY_S:
            self._ship()
        elif self._pending:
            self._drain()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic (known after close(): the writer process counts them)."""
        return dict(self._counts)

    @property
    def errors(self) -> list[str]:
        """What could not be recorded (known after close()); each also logged when it happened."""
        return list(self._errors)

    def close(self) -> None:
        """Send the rest, wait for the writer to finish the file, report what went wrong.

        Messages that could not be recorded are logged and listed in `errors`; a recording
        that could not be completed (the writer failed or died) raises RecordingError.
        """
        if self._closed:
            return
        self._closed = True
        try:
            if self._batch:
                self._ship()
            # The rest goes through communicate(), which waits with a timeout where a blocking
            # write would wait for ever on a writer that gets no CPU.
            rest = b"".join(self._pending) + _CLOSE_FRAME if not self._writer_gone else None
            self._pending.clear()
            try:
                out, _ = self._proc.communicate(rest, timeout=CLOSE_PATIENCE_S)
            except subprocess.TimeoutExpired:
                log.warning("recorder: waiting for the writer process to finish %s", self.path)
                out, _ = self._proc.communicate(timeout=CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise RecordingError(
                f"the recording's writer did not finish {self.path} within {CLOSE_TIMEOUT_S:.0f} s;"
                " it was stopped and the file reads up to its last complete chunk"
            ) from None
        finally:
            if self._proc.poll() is None:  # interrupted or timed out: do not leave it behind
                self._proc.kill()
                self._proc.wait()
        self._report(out)

    # --- internals --------------------------------------------------------------------------
    def _ship(self) -> None:
        batch, self._batch = self._batch, []
        self._shipped_at = time.monotonic()
        if self._writer_gone:
            self._lost_items += len(batch)
            return
        try:
            data = _dumps(batch)
        except Exception:
            data = _dumps(self._picklable(batch))
        self._queue(_frame(data))

    def _picklable(self, batch: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
        """The items of `batch` that pickle; the others are logged as errors and counted lost."""
        keep = []
        for item in batch:
            try:
                _dumps(item)
            except Exception as exc:
                what = getattr(item[1], "__qualname__", item[1])
                self._lost_items += 1
                if len(self._errors) < 20:
                    self._errors.append(f"{what}: cannot be sent to the writer: {exc}")
                    log.error("recorder: %s cannot be sent to the writer process: %s", what, exc)
            else:
                keep.append(item)
        return keep

    def _queue(self, data: bytes) -> None:
        if self._writer_gone:
            return
        self._pending.append(memoryview(data))
        self._pending_bytes += len(data)
        if self._pending_bytes > BACKLOG_WARN_BYTES and not self._warned_backlog:
            self._warned_backlog = True
            log.warning("recorder: the writer process is %d MiB behind; memory grows until it catches up",
                        self._pending_bytes >> 20)  # fmt: skip
        self._drain()

    def _drain(self) -> None:
        """Write queued frames as far as the pipe takes them now."""
        while self._pending:
            try:
                n = os.write(self._fd, self._pending[0])
            except BlockingIOError:
                return
            except BrokenPipeError:
                self._writer_ended()
                return
            self._pending_bytes -= n
            if n < len(self._pending[0]):
                self._pending[0] = self._pending[0][n:]
            else:
                self._pending.popleft()

    def _writer_ended(self) -> None:
        self._writer_gone = True
        self._pending.clear()
        self._pending_bytes = 0
        log.error("recorder: the writer process of %s has ended (exit status %s); the rest of the flight"
                  " is not recorded", self.path, self._proc.poll())  # fmt: skip

    def _report(self, out: bytes) -> None:
        try:
            outcome = pickle.loads(out)
        except Exception:
            raise RecordingError(
                f"the recording's writer died (exit status {self._proc.returncode}); {self.path} reads"
                " up to its last complete chunk"
            ) from None
        self._counts = outcome["counts"]
        self._errors += outcome["errors"]
        errors = outcome["error_count"] + self._lost_items
        log.debug("recorder: %d messages in %s, writer CPU %.2f s", sum(self._counts.values()),
                  self.path, outcome["cpu_s"])  # fmt: skip
        if outcome["fatal"]:
            raise RecordingError(f"writing {self.path} failed: {outcome['fatal']}")
        if errors:
            log.error("recorder: %d messages could not be recorded in %s; the first: %s", errors,
                      self.path, self._errors[0] if self._errors else "?")  # fmt: skip


def _dumps(obj: Any) -> bytes:
    """Pickle without the memo: a batch is mostly small tuples referenced once, and not
    memoising them saves a quarter of the time (the batches hold no cycles)."""
    out = io.BytesIO()
    pickler = pickle.Pickler(out, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.fast = True
    pickler.dump(obj)
    return out.getvalue()


def _frame(data: bytes) -> bytes:
    return len(data).to_bytes(8, "little") + data


def _child_env() -> dict[str, str]:
    """The writer unpickles builders by module name, so it gets this process's import path
    (with -P, nothing in front of it): the same code, whatever the working directory."""
    paths = [p or os.getcwd() for p in sys.path]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}
