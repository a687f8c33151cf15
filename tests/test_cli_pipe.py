"""``slipplan verify ... | head``: a reader that goes away ends the command quietly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots.nao.posture import stance_posture


def test_verify_into_a_closed_pipe_exits_141_without_a_traceback(tmp_path: Path) -> None:
    posture = stance_posture(np.array([0.0, 0.05, 0.0]), np.array([0.0, -0.05, 0.0]),
                             np.array([0.0, 0.0, 0.26]))  # fmt: skip
    names = tuple(posture.joints_rad)
    positions = np.tile([posture.joints_rad[n] for n in names], (20, 1))
    joints = tmp_path / "joints.csv"
    JointTrajectory(np.arange(20) / 100.0, names, positions).to_csv(joints)
    cmd = [sys.executable, "-m", "slipplan", "verify", str(joints), "--mu", "0.5"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the command prints its first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "Broken pipe" not in err and "Exception" not in err
