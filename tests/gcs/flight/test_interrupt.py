"""Ctrl-C during a flight lands the fleet, finishes the recording and says so."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from gcs.flight.free_ports import free_port_run
from gcs.record.reader import read_messages


def test_sigint_lands_everyone_and_closes_the_recording(tmp_path):
    record = tmp_path / "flight.mcap"
    cmd = [
        sys.executable, "-m", "gcs.cli", "fly", "--mission", "triangle", "--duration", "60",
        "--base-port", str(free_port_run(11)), "--fleet-base-port", str(free_port_run(11)),
        "--no-qgc-link", "--record", str(record),
    ]  # fmt: skip
    env = {**os.environ, "COLUMNS": "200"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []
    try:
        deadline = time.monotonic() + 120
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if "mission starts" in line:
                break
            assert time.monotonic() < deadline, "the mission never started"
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = "".join(lines) + out
    assert "stop requested: landing the fleet" in text
    assert "11 done" in text  # every aircraft landed and disarmed
    assert proc.returncode != 0  # the mission's objectives were not all met
    assert "objective failed finite-time: flight interrupted" in text
    assert any(m.topic.startswith("/mavlink/") for m in read_messages(Path(record), strict=True))
