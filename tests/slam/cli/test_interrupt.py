"""A Ctrl-C during mapping: exit code 130 and one line, not a traceback from a compiled function."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from slam.cli.common import _raise_interrupt, _swallowed_ctrl_c_quiet, state
from slam.cli.progress import progress_bar
from slam.errors import signal_handlers
from slam.io.output_folder import output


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


def test_ctrl_c_at_the_terminal_reaches_the_simulators_workers_and_prints_one_line(
    tmp_path: Path,
) -> None:
    """A terminal's Ctrl-C goes to the whole process group: the pool's workers must stay quiet."""
    out = tmp_path / "sim"
    with output(out, "simulate") as staging:
        (staging / "run.bag").write_bytes(b"the previous drive")
    command = [sys.executable, "-m", "slam", "simulate", str(out), "--seconds", "3"]
    command += ["--columns", "512", "--workers", "2"]
    sim = subprocess.Popen(
        command,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    children = Path(f"/proc/{sim.pid}/task/{sim.pid}/children")
    deadline = time.monotonic() + 60
    while len(children.read_text().split()) < 3 and time.monotonic() < deadline:
        assert sim.poll() is None, sim.communicate()  # 2 workers and the resource tracker
        time.sleep(0.05)
    time.sleep(0.5)  # the workers are importing: where a Ctrl-C of theirs shows a traceback
    os.killpg(sim.pid, signal.SIGINT)
    _, stderr = sim.communicate(timeout=60)
    assert sim.returncode == 130, stderr
    lines = [line for line in stderr.splitlines() if line.strip() and "scans" not in line]
    assert lines == [f"interrupted: nothing new was written: {out} keeps its previous result"]
    assert (out / "run.bag").read_bytes() == b"the previous drive"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim"]


def test_a_ctrl_c_that_compiled_code_swallowed_stops_at_the_next_progress_update() -> None:
    """numba's compiler calls back into Python; a Ctrl-C raised in that callback is ignored by its
    caller, and the command must still stop."""
    with signal_handlers((signal.SIGINT,), _raise_interrupt), progress_bar("mapping") as update:
        update(1, 10)
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.1)  # the handler runs at the next bytecode
        except KeyboardInterrupt:
            pass  # what the compiled caller does with it
        try:
            with pytest.raises(KeyboardInterrupt):
                update(2, 10)
        finally:
            state.interrupted = False


def test_a_ctrl_c_that_compiled_code_swallowed_prints_no_traceback(capsys) -> None:
    class Callback:  # Python reports what a __del__ raises as ctypes does a callback's
        def __del__(self) -> None:
            raise KeyboardInterrupt

    try:
        with _swallowed_ctrl_c_quiet():
            Callback()
        assert state.interrupted
    finally:
        state.interrupted = False
    assert "Exception ignored" not in capsys.readouterr().err
