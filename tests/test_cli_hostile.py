"""Every command over a table of hostile inputs: exit 2, one line on stderr, no traceback, and
nothing written or changed anywhere.

The inputs are the ones a careless or hostile user types: outputs in /proc (a file system that
takes no new files), under a regular file, named "" or ".", with an unknown image suffix, over
a folder of the user's own files; inputs that are folders, garbage bytes, missing files; and
numbers outside their documented ranges. Each case runs in a fresh working folder whose whole
tree (names, sizes, modification times) must be the same afterwards.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from slipplan.cli import main

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
WOOD = str(PROBLEMS / "flat_wood.toml")
UNWRITABLE = "/proc"  # a folder no process can create files in, whatever its rights


@pytest.fixture(scope="module")
def earlier_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished `slipplan run` of the default problem: plan.json, joints.csv and so on."""
    out = tmp_path_factory.mktemp("hostile") / "run"
    assert main(["run", "-o", str(out), "--quiet"]) == 0
    return out


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """Every file and folder under ``root``: relative path -> (size, mtime_ns)."""
    out = {}
    for path in sorted(root.rglob("*")):
        stat = path.lstat()
        out[str(path.relative_to(root))] = (stat.st_size if path.is_file() else 0, stat.st_mtime_ns)
    return out


@pytest.fixture
def workdir(tmp_path: Path, earlier_run: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder (also the current folder) with the inputs the table refers to."""
    shutil.copytree(earlier_run, tmp_path / "run")
    (tmp_path / "afile").write_text("a regular file\n")
    (tmp_path / "garbage.npz").write_bytes(os.urandom(200))
    (tmp_path / "garbage.json").write_bytes(b"\xff\xfe\x00garbage")
    (tmp_path / "garbage.csv").write_text("time_s,LKneePitch\n0,x\n")
    (tmp_path / "garbage.toml").write_bytes(b"\x00\x01[[[ not toml")
    (tmp_path / "folder.csv").mkdir()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("a user's own notes\n")
    (mine / "plan.json").write_text("{}\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


PLAN = "run/plan.json"
JOINTS = "run/joints.csv"

CASES = {
    "chart": [
        ["-o", "x.txt"],
        ["-o", f"{UNWRITABLE}/x.png"],
        ["-o", "afile/x.png"],
        ["-o", ""],
        ["-o", "mine"],
        ["-o", "ok.png", "--data", f"{UNWRITABLE}/d.npz"],
        ["-o", "ok.png", "--data", "d.txt"],
        ["-o", "ok.png", "--data", "ok.png"],
        ["-o", "run/side.png"],
        ["--resolution-mm", "0"],
        ["--d-mm", "-5"],
        ["--mu", "nan"],
    ],
    "max-step": [
        ["--mu", "-1"],
        ["--mu", "nan"],
        ["--mu", "0.5", "--slope-deg", "90"],
        ["--surface", "ice"],
        ["--leg-min-mm", "300"],
        ["--mu", "0.1", "--slope-deg", "30"],
        ["--robot", "nao", "--mu", "0.3", "--time-budget-s", "0"],
        ["--robot", "nao", "--mu", "0.3", "--time-budget-s", "nan"],
    ],
    "plan": [
        [WOOD, "-o", f"{UNWRITABLE}/p"],
        [WOOD, "-o", "afile/p"],
        [WOOD, "-o", "afile"],
        [WOOD, "-o", ""],
        [WOOD, "-o", "."],
        [WOOD, "-o", "run"],
        [WOOD, "-o", "mine", "--force"],
        [UNWRITABLE, "-o", "p"],
        ["missing.toml", "-o", "p"],
        ["garbage.toml", "-o", "p"],
        ["afile", "-o", "p"],
    ],
    "ik": [
        ["garbage.npz", "-o", "j.csv"],
        ["garbage.json", "-o", "j.csv"],
        ["folder.csv", "-o", "j.csv"],
        ["missing.json", "-o", "j.csv"],
        [JOINTS, "-o", "j.csv"],
        [PLAN, "-o", f"{UNWRITABLE}/j.csv"],
        [PLAN, "-o", "afile/j.csv"],
        [PLAN, "-o", "j.txt"],
        [PLAN, "-o", ""],
        [PLAN, "-o", "run/joints.csv"],
        [PLAN, "-o", "mine"],
        [PLAN, "-o", "j.csv", "--rate-hz", "0"],
        [PLAN, "-o", "j.csv", "--rate-hz", "nan"],
        [PLAN, "-o", "j.csv", "--tolerance-m", "-1"],
        [PLAN, "-o", "j.csv", "--rate-hz", "1e6"],
        [PLAN, "-o", "j.csv", "--clearance-m", "0.5"],
    ],
    "verify": [
        [JOINTS, "--mu", "0.5", "--plot", "u.txt"],
        [JOINTS, "--mu", "0.5", "--plot", f"{UNWRITABLE}/u.png"],
        [JOINTS, "--mu", "0.5", "-o", f"{UNWRITABLE}/r.json"],
        [JOINTS, "--mu", "0.5", "-o", "ok.json", "--plot", f"{UNWRITABLE}/u.png"],
        [JOINTS, "--mu", "0.5", "-o", "afile/r.json"],
        [JOINTS, "--mu", "0.5", "-o", "r.json", "--plot", "r.json"],
        [JOINTS, "--mu", "0.5", "-o", "run/verification.json"],
        [JOINTS, "--mu", "0"],
        [JOINTS, "--mu", "nan"],
        [JOINTS, "--problem", UNWRITABLE],
        [JOINTS, "--problem", "missing.toml"],
        [JOINTS, "--problem", "garbage.toml"],
        ["garbage.csv", "--mu", "0.5"],
        ["garbage.json", "--mu", "0.5"],
        ["folder.csv", "--mu", "0.5"],
        ["missing.csv", "--mu", "0.5"],
        ["afile", "--mu", "0.5"],
        [JOINTS, "--mu", "0.5", "--gap-tol-m", "-1"],
    ],
    "run": [
        ["-o", ""],
        ["-o", "."],
        ["-o", f"{UNWRITABLE}/x"],
        ["-o", "afile/x"],
        ["-o", "afile"],
        ["-o", "run"],
        ["-o", "mine", "--force"],
        ["-o", "r", "--rate-hz", "0"],
        ["-o", "r", "--rate-hz", "nan"],
        ["-o", "r", "--rate-hz", "1e6"],
        ["-o", "r", "--clearance-m", "0.5"],
        ["-o", "r", "--clearance-m", "-1"],
        ["missing.toml", "-o", "r"],
        ["garbage.toml", "-o", "r"],
        [UNWRITABLE, "-o", "r"],
    ],
    "atlas": [
        ["missing.toml", "-o", "a"],
        ["garbage.toml", "-o", "a"],
        ["afile", "-o", "a"],
        [UNWRITABLE, "-o", "a"],
    ],
    "batch": [
        [WOOD, "-o", f"{UNWRITABLE}/b"],
        [WOOD, "-o", "afile/b"],
        [WOOD, "-o", "afile"],
        [WOOD, "-o", ""],
        [WOOD, "-o", "mine"],
        ["missing.toml", "-o", "b"],
        ["garbage.toml", "-o", "b"],
        ["-o", "b"],
        ["--sweep", "missing.toml", "-o", "b"],
        ["--sweep", "garbage.toml", "-o", "b"],
        [WOOD, "-o", "b", "--workers", "0"],
    ],
}


def test_every_command_is_in_the_table() -> None:
    from slipplan.cli import _command_modules

    names = {module.NAME for module in _command_modules()}  # type: ignore[attr-defined]
    missing = names - set(CASES)
    # commands added later by other work must join the table
    assert not missing - {"simulate", "animate"}, missing


@pytest.mark.parametrize(
    "argv",
    [[command, *args] for command, table in CASES.items() for args in table],
    ids=lambda argv: " ".join(repr(a) if a == "" else a for a in argv),
)
def test_hostile_input_exits_2_with_one_line_and_writes_nothing(
    argv: list[str], workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _tree(workdir)
    code = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"slipplan {argv[0]}: error: "), err
    assert "Traceback" not in err
    assert _tree(workdir) == before  # nothing written, nothing changed, no temporary left


def test_an_os_error_while_moving_outputs_is_one_line(
    workdir: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A read-only file system seen at the last step (as root, modes do not stop writes, so
    the refusal is injected where the operating system would give it)."""
    import errno

    import slipplan._io as io_module

    def read_only(*args: object) -> None:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(io_module.os, "replace", read_only)
    monkeypatch.setattr(io_module.os, "link", read_only)
    before = _tree(workdir)
    code = main(["chart", "-o", "f.png", "--d-mm", "50", "--mu", "0.5", "--resolution-mm", "5"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "Read-only file system" in err and len(err.splitlines()) == 1
    assert _tree(workdir) == before


def test_a_subprocess_gets_no_traceback(workdir: Path) -> None:
    """The same promise through the console entry point (a fresh interpreter)."""
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "slipplan", "chart", "-o", f"{UNWRITABLE}/x.png"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
