"""Outputs never lose what the user had: inputs, other files and the current directory are
refused before any work, a previous result is replaced whole, an interrupt leaves old or new."""

from __future__ import annotations

import ctypes
import json
import multiprocessing
import os
import signal
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.errors import SlamError, workers_deaf_to_ctrl_c
from slam.io import output_folder
from slam.io.output_folder import MARKER, check_output, interrupt_message, output, reset_events
from tests.bagmaker import write_sensor_bag
from tests.slam.cli.test_cli_bad_input import assert_one_line_error
from tests.slam.planar.test_room import scan_room, write_ydlidar_csv

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (hidden ones too) with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture
def room_scan(tmp_path: Path) -> Path:
    path = tmp_path / "scans" / "scan0.csv"
    path.parent.mkdir()
    write_ydlidar_csv(path, *scan_room(0))
    return path


def test_an_output_folder_holding_the_input_is_refused_even_with_force(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (data / "scout.bag").write_bytes(b"the user's recording")
    (data / "notes.txt").write_text("mine\n")
    before = snapshot(tmp_path)
    for extra in ([], ["--force"]):
        result = run("map2d", data / "scout.bag", "--out", data, *extra)
        assert_one_line_error(result, str(data), "holds the input", "scout.bag")
        result = run("filter", data / "scout.bag", data / "scout.bag", "--filter", "voxel", *extra)
        assert_one_line_error(result, "is the input", "scout.bag")
    result = run("map2d", data / "scout.bag", "--out", tmp_path, "--force")
    assert_one_line_error(result, str(tmp_path), "holds the input")
    assert snapshot(tmp_path) == before  # nothing touched, no staging folder left


def test_the_current_directory_and_above_are_refused(
    tmp_path: Path, room_scan: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    work = tmp_path / "user" / "work"
    work.mkdir(parents=True)
    (work / "mine.txt").write_text("mine\n")
    monkeypatch.chdir(work)
    before = snapshot(tmp_path)
    for out in (".", str(work), "..", str(work.parent)):
        result = run("room", room_scan, "--out", out, "--force")
        assert_one_line_error(result, os.path.abspath(out), "current directory")
    assert snapshot(tmp_path) == before


def test_other_files_are_refused_and_force_replaces_the_folder_whole(
    tmp_path: Path, room_scan: Path
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("mine\n")
    assert_one_line_error(run("room", room_scan, "--out", out), str(out), "mine.txt", "--force")
    assert snapshot(out) == {"mine.txt": b"mine\n"}
    result = run("room", room_scan, "--out", out, "--force")
    assert result.exit_code == 0, result.output
    assert not (out / "mine.txt").exists() and (out / "room.json").exists()
    assert json.loads((out / MARKER).read_text())["command"] == "room"
    (out / "old_plot.png").write_bytes(b"from an earlier run")  # a file the new run does not write
    marker = json.loads((out / MARKER).read_text())
    (out / MARKER).write_text(json.dumps({**marker, "files": [*marker["files"], "old_plot.png"]}))
    result = run("room", room_scan, "--out", out)  # a previous room result: replaced, not merged
    assert result.exit_code == 0, result.output
    assert not (out / "old_plot.png").exists() and (out / "room.json").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    other = run("map2d", room_scan, "--out", out)  # another command's result is not replaced
    assert_one_line_error(other, str(out), "a `slam room` result")


def test_a_file_where_a_folder_is_wanted_and_an_unwritable_place_are_refused(
    tmp_path: Path, room_scan: Path
) -> None:
    blocker = tmp_path / "file.txt"
    blocker.write_text("mine\n")
    assert_one_line_error(run("room", room_scan, "--out", blocker), "file.txt", "is a file")
    result = run("room", room_scan, "--out", blocker / "sub")
    assert_one_line_error(result, "cannot write there", "is a file, not a folder")
    assert blocker.read_text() == "mine\n"


def test_an_unwritable_out_is_refused_before_the_mapping(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bag = tmp_path / "run.bag"
    write_sensor_bag(bag, "ros1", scans=2)

    def no_mapping(*args: object) -> None:
        raise AssertionError("the mapping started")

    monkeypatch.setattr("slam.cli.run.Mapper.run", no_mapping)
    result = run("run", bag, "--out", bag / "out")
    assert_one_line_error(result, "cannot write there", "run.bag is a file")
    if os.geteuid() != 0:  # root writes anywhere: the permission check only means something else
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o555)
        assert_one_line_error(run("run", bag, "--out", locked / "out"), "not writable")


def test_simulate_does_not_overwrite_a_bag_it_did_not_write(tmp_path: Path) -> None:
    (tmp_path / "run.bag").write_bytes(b"a recording from the park")
    result = run("simulate", tmp_path, "--seconds", "0.2")
    assert_one_line_error(result, str(tmp_path), "run.bag", "--force")
    assert (tmp_path / "run.bag").read_bytes() == b"a recording from the park"


def test_filter_refuses_an_existing_file_and_force_replaces_it(tmp_path: Path) -> None:
    bag, target = tmp_path / "in.bag", tmp_path / "out.bag"
    write_sensor_bag(bag, "ros1", scans=2)
    target.write_bytes(b"another bag")
    result = run("filter", bag, target, "--filter", "voxel")
    assert_one_line_error(result, "out.bag exists", "--force")
    assert target.read_bytes() == b"another bag"
    result = run("filter", bag, target, "--filter", "voxel", "--force")
    assert result.exit_code == 0, result.output
    assert target.read_bytes()[:13] == b"#ROSBAG V2.0\n"


def _ctrl_c() -> None:
    raise KeyboardInterrupt


def _sigterm() -> None:
    os.kill(os.getpid(), signal.SIGTERM)  # a scheduler's kill, a closed terminal's stop


def _sighup() -> None:
    os.kill(os.getpid(), signal.SIGHUP)  # the terminal closed, the ssh session dropped


@pytest.mark.parametrize("stop", [_ctrl_c, _sigterm, _sighup])
def test_an_interrupt_while_writing_keeps_the_previous_result(
    tmp_path: Path, room_scan: Path, monkeypatch: pytest.MonkeyPatch, stop
) -> None:
    """Ctrl-C, SIGTERM and SIGHUP alike: the old result whole, no staging left, one line."""
    out = tmp_path / "out"
    assert run("room", room_scan, "--out", out).exit_code == 0
    before = snapshot(out)

    def half_written(points, fitted, cfg, counts, staging: Path) -> None:
        (staging / "room.json").write_text("{")
        stop()

    monkeypatch.setattr("slam.cli.room.write_room", half_written)
    result = run("room", room_scan, "--out", out)
    assert result.exit_code == 130
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert lines == [f"interrupted: nothing new was written: {out} keeps its previous result"]
    assert snapshot(out) == before
    fresh = tmp_path / "fresh"
    result = run("room", room_scan, "--out", fresh)
    assert f"{fresh} was not created" in result.output and not fresh.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scans"]
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    assert signal.getsignal(signal.SIGHUP) == signal.SIG_DFL


def test_an_interrupt_during_the_swap_lands_after_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    final = tmp_path / "result"
    with output(final, "test") as staging:
        (staging / "a.txt").write_text("old")
    replace = os.replace

    def interrupted_replace(src: Path, dst: Path) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # held back until the swap is over
        replace(src, dst)

    monkeypatch.setattr(output_folder.os, "replace", interrupted_replace)
    reset_events()
    with pytest.raises(KeyboardInterrupt), output(final, "test") as staging:
        (staging / "b.txt").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "b.txt"]
    assert interrupt_message() == f"{final} was written complete"
    assert [p.name for p in tmp_path.iterdir()] == ["result"]


def test_a_failure_inside_leaves_nothing_and_the_old_result(tmp_path: Path) -> None:
    final = tmp_path / "result"
    with output(final, "test") as staging:
        (staging / "a.txt").write_text("old")
    with pytest.raises(SlamError), output(final, "test") as staging:
        (staging / "b.txt").write_text("new")
        raise SlamError("bad input")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "a.txt"]
    with pytest.raises(SlamError), output(final, "test", kind="in_place") as here:
        assert here == final and not any(final.iterdir())  # the previous result is held aside
        (final / "b.txt").write_text("new")
        raise SlamError("a step failed")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "a.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["result"]


def write_study_spec(folder: Path) -> Path:
    bag = folder / "data" / "run.bag"
    bag.parent.mkdir(parents=True)
    write_sensor_bag(bag, "ros1", scans=2)
    spec = folder / "specs" / "study.yaml"
    spec.parent.mkdir()
    spec.write_text(f"name: s\nbags: [{{path: {bag}}}]\nfilters: [none]\ngnss: [all]\n")
    return spec


def test_compare_refuses_a_foreign_folder_without_offering_a_force_it_lacks(
    tmp_path: Path,
) -> None:
    spec = write_study_spec(tmp_path)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine\n")
    result = run("compare", spec, "--out", mine)
    assert_one_line_error(result, str(mine), "notes.txt")
    assert "--force" not in result.output
    assert_one_line_error(run("compare", spec, "--out", spec.parent), "holds the input")


def test_an_interrupted_study_says_in_one_line_what_it_keeps(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = write_study_spec(tmp_path)
    out = tmp_path / "study"

    def interrupted_study(spec, out: Path, *args: object) -> None:
        output_folder.claim_folder(out, "compare")
        raise KeyboardInterrupt

    monkeypatch.setattr("slam.cli.compare.run_study", interrupted_study)
    result = run("compare", spec, "--out", out)
    assert result.exit_code == 130
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("interrupted: "), result.output
    assert f"{out} keeps what was finished so far" in lines[0]
    assert "nothing was written" not in lines[0]


def test_a_previous_result_with_files_added_by_the_user_is_refused(
    tmp_path: Path, room_scan: Path
) -> None:
    out = tmp_path / "out"
    assert run("room", room_scan, "--out", out).exit_code == 0
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    result = run("room", room_scan, "--out", out)
    assert_one_line_error(result, str(out), "did not write", "notes.txt", "--force")
    assert snapshot(out) == before
    final = tmp_path / "nested"
    with output(final, "test") as staging:
        (staging / "run").mkdir()
        (staging / "run" / "a.txt").write_text("old")
    (final / "run" / "eval").mkdir()  # e.g. `slam evaluate nested/run --out nested/run/eval`
    with pytest.raises(SlamError, match="run/eval"), output(final, "test"):
        pass
    assert (final / "run" / "eval").is_dir()


def test_an_output_through_a_link_replaces_the_linked_result_and_keeps_the_link(
    tmp_path: Path, room_scan: Path
) -> None:
    target, link = tmp_path / "results" / "room", tmp_path / "latest"
    assert run("room", room_scan, "--out", target).exit_code == 0
    (target / "room.json").write_text("{}")  # stands for the previous result
    link.symlink_to(target, target_is_directory=True)
    result = run("room", room_scan, "--out", link)
    assert result.exit_code == 0, result.output
    assert link.is_symlink() and link.resolve() == target
    assert json.loads((target / "room.json").read_text())["walls"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["latest", "results", "scans"]


def _exit_with_sigint_ignored() -> None:
    os._exit(int(signal.getsignal(signal.SIGINT) == signal.SIG_IGN))


def test_workers_started_under_the_guard_are_deaf_to_ctrl_c() -> None:
    """A Ctrl-C at the terminal reaches the whole process group: a worker that took it would
    print its own traceback, so only the command itself may see it, and stops its workers."""
    context = multiprocessing.get_context("spawn")
    with workers_deaf_to_ctrl_c():
        child = context.Process(target=_exit_with_sigint_ignored)
        child.start()
    child.join(30)
    assert child.exitcode == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # and we still hear


def test_a_trajectory_named_in_a_map2d_config_is_an_input_too(tmp_path: Path) -> None:
    bag, data = tmp_path / "scout.bag", tmp_path / "data"
    bag.write_bytes(b"a recording")
    data.mkdir()
    (data / "traj.txt").write_text("0 0 0 0 0 0 0 1\n")
    config = tmp_path / "map2d.yaml"
    config.write_text(f"trajectory: {data / 'traj.txt'}\n")
    result = run("map2d", bag, "--config", config, "--out", data, "--force")
    assert_one_line_error(result, "holds the input", "traj.txt")
    assert (data / "traj.txt").exists()


def test_a_ctrl_c_inside_an_exec_still_exits_130(
    tmp_path: Path, room_scan: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Python 3.11 notes a KeyboardInterrupt that leaves an exec() (dataclasses make classes so,
    at import) and at exit kills itself with SIGINT, whatever exit code was chosen."""
    flag = ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt")

    def interrupted_in_exec(*args: object) -> None:
        exec("raise KeyboardInterrupt")

    monkeypatch.setattr("slam.cli.room.write_room", interrupted_in_exec)
    result = run("room", room_scan, "--out", tmp_path / "out")
    assert result.exit_code == 130
    assert flag.value == 0


def test_an_interrupted_demo_speaks_only_of_its_own_folder(tmp_path: Path) -> None:
    """The demo's steps write inside its folder, held in place: an interrupt undoes them all,
    and the message says so once, not step by step."""
    final = tmp_path / "demo"
    with output(final, "demo", kind="in_place"):
        (final / "a.txt").write_text("old")
    reset_events()
    with pytest.raises(KeyboardInterrupt), output(final, "demo", kind="in_place"):
        with output(final / "sim", "simulate") as staging:
            (staging / "b.txt").write_text("new")
        with output(final / "run", "run"):
            raise KeyboardInterrupt
    assert interrupt_message() == f"nothing new was written: {final} keeps its previous result"
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "a.txt"]


def test_a_link_to_nothing_is_named_as_such(tmp_path: Path, room_scan: Path) -> None:
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "gone")
    result = run("room", room_scan, "--out", link)
    assert_one_line_error(result, str(link), "is a link to nothing")
    assert link.is_symlink() and not (tmp_path / "gone").exists()


def test_home_and_the_root_are_refused_even_with_force(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--force replaces a folder whole, so it must never reach the user's home or a folder
    above it (the root is above the current directory, and refused as such)."""
    home = tmp_path / "home" / "user"
    home.mkdir(parents=True)
    (home / "thesis.tex").write_text("mine\n")
    monkeypatch.setenv("HOME", str(home))
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")  # the current directory is not what refuses these
    before = snapshot(tmp_path)
    for out in (home, home.parent):
        with pytest.raises(SlamError, match="is home or above it"):
            check_output(out, "room", force=True)
    with pytest.raises(SlamError, match="choose a new folder"):
        check_output(Path("/"), "room", force=True)
    assert snapshot(tmp_path) == before


def test_only_the_staging_folders_of_dead_runs_are_cleared(tmp_path: Path) -> None:
    """A run that died leaves its hidden staging folder: the next run removes it. A staging
    folder whose process still runs (another run writing the same output) is left alone."""
    dead = multiprocessing.get_context("spawn").Process(target=os.getpid)
    dead.start()
    dead.join(30)
    final = tmp_path / "result"
    stale = tmp_path / f".result.partial-{dead.pid}"
    live = tmp_path / f".result.partial-{os.getppid()}"
    for folder in (stale, live):
        folder.mkdir()
        (folder / "half.txt").write_text("half")
    with output(final, "test") as staging:
        (staging / "a.txt").write_text("new")
    assert not stale.exists()
    assert (live / "half.txt").read_text() == "half"
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "a.txt"]


def test_a_result_that_cannot_be_moved_in_keeps_both(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The previous result goes back, and the new one stays staged, named in the one line (a
    full disk, another process making the folder meanwhile)."""
    final = tmp_path / "result"
    with output(final, "test") as staging:
        (staging / "a.txt").write_text("old")
    replace = os.replace

    def refused_in(src: Path, dst: Path) -> None:
        if Path(dst) == final and Path(src).name == "result":  # the new one, not the old
            raise OSError(28, "No space left on device")
        replace(src, dst)

    monkeypatch.setattr(output_folder.os, "replace", refused_in)
    with pytest.raises(SlamError, match="could not be moved in") as error:
        with output(final, "test") as staging:
            (staging / "b.txt").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "a.txt"]
    kept = next(tmp_path.glob(".result.partial-*"))
    assert str(kept) in str(error.value) and (kept / "result" / "b.txt").read_text() == "new"


def test_a_mount_point_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A folder another file system is mounted on cannot be renamed: the result would be lost
    at the end."""
    monkeypatch.setattr(output_folder.os.path, "ismount", lambda p: Path(p) == tmp_path / "m")
    with pytest.raises(SlamError, match="is a mount point"), output(tmp_path / "m", "test"):
        raise AssertionError("the work started")


def test_an_output_written_with_dots_is_the_folder_it_names(
    tmp_path: Path, room_scan: Path
) -> None:
    result = run("room", room_scan, "--out", tmp_path / "fresh" / "sub" / "..")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "fresh").iterdir())[:2] == [MARKER, "config.yaml"]
    assert not (tmp_path / "fresh" / "sub").exists()
