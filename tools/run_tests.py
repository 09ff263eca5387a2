"""`python -m tools.run_tests`: the whole test suite in two phases, the README's test command.

1. Every test that runs on simulated time (lockstep flights, the ideal model, codecs, units),
   on both cores (pytest-xdist, each module whole on one worker).
2. Then the wall-clock tests (`wall_clock`: PX4 SIH instances, real-time and namespaced
   flights), one at a time, with the machine to themselves.

Why two phases and not one run: a wall-clock flight judged beside a lockstep worker that holds a
core at 100 % is judged on the CPU it was left, not on its control. In one run (a worker of their
own at nice -10, the others beside it) they failed CI on objectives they hold alone: PX4's four
leaders 0.32 m steady error against 0.3 m, the namespaced flight 6.56 m (2026-12-17, stop 26).

Both phases always run (a failure in the first does not hide the second's); the exit status is
the first nonzero one. Arguments after the command go to both pytest runs (`-x`, `-k name`, ...).
"""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys
import time

log = logging.getLogger("tools.run_tests")

SIMULATED_TIME_WORKERS = "2"  # the machine's two cores, each worker CPU-bound on lockstep flights
PHASES = (
    ("simulated time, on both cores", ["-m", "not wall_clock", "-n", SIMULATED_TIME_WORKERS]),
    ("wall clock, one at a time", ["-m", "wall_clock", "-n", "0"]),
)
NO_TESTS_COLLECTED = 5  # pytest's exit status when a phase selects nothing (e.g. `-k` matches one phase)


def run_phases(pytest_args: list[str]) -> int:
    status = 0
    for name, phase_args in PHASES:
        log.info("phase: %s", name)
        started = time.monotonic()
        rc = subprocess.run([sys.executable, "-m", "pytest", *phase_args, *pytest_args]).returncode
        log.info("phase %s: exit %d after %.0f s", name, rc, time.monotonic() - started)
        if rc not in (0, NO_TESTS_COLLECTED) and status == 0:
            status = rc
    return status


def main() -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.run_tests", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    _, pytest_args = ap.parse_known_args()
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    return run_phases(pytest_args)


if __name__ == "__main__":
    sys.exit(main())
