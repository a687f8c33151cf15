"""A process killed while writing (SIGKILL: no handler runs) leaves its hidden temporary
behind; the next write to the same place removes it, and only it: the temporaries of live
processes and every file a user wrote stay."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from slipplan._io import (
    TEMPORARY_NAME,
    output_folder,
    process_alive,
    remove_stale_temporaries,
    temporary_path,
    write_text,
)


def _dead_pid() -> int:
    """The pid of a process that has exited and been reaped."""
    child = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                           capture_output=True, text=True, check=True)  # fmt: skip
    pid = int(child.stdout)
    assert not process_alive(pid)
    return pid


def test_process_alive_tells_a_live_process_from_a_reaped_one() -> None:
    assert process_alive(os.getpid())
    assert process_alive(os.getppid())
    assert not process_alive(_dead_pid())
    assert not process_alive(0) and not process_alive(-5)


def test_temporary_names_carry_the_writers_pid_and_are_recognised(tmp_path: Path) -> None:
    name = temporary_path(tmp_path / "out").name
    found = TEMPORARY_NAME.match(name)
    assert found is not None
    assert (found["name"], int(found["pid"]), found["kind"]) == ("out", os.getpid(), "tmp")
    for other in ("out", ".out", ".out.tmp", f".out.{os.getpid()}.tmp", ".out.12.abcdefgh.tmp"):
        assert TEMPORARY_NAME.match(other) is None, other


def test_a_sigkilled_run_leaves_its_temporary_and_the_next_run_removes_it(tmp_path: Path) -> None:
    target = tmp_path / "run"
    code = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from slipplan._io import output_folder
        with output_folder("out_dir", Path({str(target)!r})) as tmp:
            (tmp / "plan.json").write_text("half")
            print(tmp.name, flush=True)
            time.sleep(60)
    """)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    left = tmp_path / child.stdout.readline().strip()
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    assert left.is_dir() and (left / "plan.json").read_text() == "half"  # nothing cleaned it
    assert not target.exists()
    # beside it: a live process's temporary and user files with look-alike names
    live = tmp_path / f".run.{os.getppid()}.0123abcd.tmp"
    live.mkdir()
    users = [tmp_path / ".run.notes", tmp_path / f".run.{child.pid}.tmp", tmp_path / "run.bak"]
    for path in users:
        path.write_text("mine")
    with output_folder("out_dir", target) as tmp:
        (tmp / "plan.json").write_text("whole")
    assert not left.exists()
    assert (target / "plan.json").read_text() == "whole"
    assert live.is_dir()
    assert all(path.read_text() == "mine" for path in users)


def test_a_files_temporary_of_a_dead_process_goes_with_the_next_write(tmp_path: Path) -> None:
    pid = _dead_pid()
    stale = tmp_path / f".summary.txt.{pid}.89abcdef.tmp"
    stale.write_text("half")
    other = tmp_path / f".other.txt.{pid}.89abcdef.tmp"  # another target's: not this write's
    other.write_text("half")
    write_text(tmp_path / "summary.txt", "whole\n")
    assert not stale.exists()
    assert other.exists()
    assert remove_stale_temporaries(tmp_path) == [other]  # any target's, when asked


def test_an_old_folder_stays_while_its_target_is_missing(tmp_path: Path) -> None:
    """A run killed between moving the earlier outputs aside (``.old``) and moving the new ones
    in leaves the earlier ones only there: they are kept until the target exists again."""
    pid = _dead_pid()
    old = tmp_path / f".run.{pid}.0badc0de.old"
    old.mkdir()
    (old / "plan.json").write_text("earlier")
    assert remove_stale_temporaries(tmp_path, "run") == []
    assert (old / "plan.json").read_text() == "earlier"
    (tmp_path / "run").mkdir()
    assert remove_stale_temporaries(tmp_path, "run") == [old]


@pytest.mark.parametrize("kind", ["tmp", "old"])
def test_a_live_processes_temporary_is_never_removed(tmp_path: Path, kind: str) -> None:
    (tmp_path / "run").mkdir()
    live = tmp_path / f".run.{os.getppid()}.00000000.{kind}"
    live.mkdir()
    start = time.perf_counter()
    assert remove_stale_temporaries(tmp_path) == []
    assert live.is_dir()
    assert time.perf_counter() - start < 5.0
