"""A Ctrl-C during mapping: exit code 130 and one line, not a traceback from a compiled function."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path


def test_ctrl_c_during_mapping_is_one_line_and_leaves_nothing(
    sim_row: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    command = [sys.executable, "-m", "slam", "run", str(sim_row / "run.bag"), "--out", str(out)]
    run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".run.partial-*")) and time.monotonic() < deadline:
        assert run.poll() is None, run.communicate()
        time.sleep(0.1)
    time.sleep(4.0)  # into the numba-compiled refinement (the whole drive takes far longer)
    assert run.poll() is None, "the run ended before it was interrupted"
    run.send_signal(signal.SIGINT)
    _, stderr = run.communicate(timeout=60)
    assert run.returncode == 130, stderr
    lines = [line for line in stderr.splitlines() if line.strip() and "scans" not in line]
    assert lines == [f"interrupted: nothing new was written: {out} was not created"], stderr
    assert list(tmp_path.iterdir()) == []  # no staging folder left
