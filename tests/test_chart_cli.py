"""``slipplan chart`` and ``slipplan max-step``: outputs, no overwrite, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slipplan.cli import main
from slipplan.model.regions import Region, region_map
from slipplan.model.safestep import max_safe_step


def test_chart_writes_png_and_label_data(tmp_path: Path) -> None:
    out, data = tmp_path / "fig.png", tmp_path / "labels.npz"
    argv = ["chart", "-o", str(out), "--d-mm", "20", "90", "--mu", "0.3", "0.8"]
    assert main([*argv, "--resolution-mm", "2", "--data", str(data)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with np.load(data) as npz:
        np.testing.assert_allclose(npz["D_m"], [0.02, 0.09])
        np.testing.assert_allclose(npz["mu"], [0.3, 0.8])
        for i, d in enumerate((0.02, 0.09)):
            for j, mu in enumerate((0.3, 0.8)):
                labels, x = npz[f"labels_{i}_{j}"], npz[f"x_m_{i}_{j}"]
                ref = region_map(d, mu, resolution_m=0.002)
                inside = (x >= -1e-12) & (x <= d + 1e-12)
                # Panels share one x span: the extra columns are unreachable, the rest is
                # exactly the region map of (D, mu).
                assert np.all(labels[:, ~inside] == Region.UNREACHABLE)
                np.testing.assert_array_equal(labels[:, inside], ref.labels)


def test_chart_refuses_to_overwrite_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "figure6.png"
    out.write_bytes(b"user's file")
    argv = ["chart", "-o", str(out), "--d-mm", "50", "--mu", "0.5", "--resolution-mm", "4"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists" in err and "Traceback" not in err
    assert out.read_bytes() == b"user's file"
    data = tmp_path / "d.npz"
    data.write_bytes(b"keep")
    fresh = tmp_path / "new.png"
    argv_new = ["chart", "-o", str(fresh), "--d-mm", "50", "--mu", "0.5", "--resolution-mm", "4"]
    assert main([*argv_new, "--data", str(data)]) == 2  # the data file is protected too
    assert data.read_bytes() == b"keep" and not fresh.exists()
    assert main([*argv, "--force"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--mu", "0"], "--mu"),
        (["--mu", "nan"], "--mu"),
        (["--d-mm", "-5"], "--d-mm"),
        (["--resolution-mm", "0"], "--resolution-mm"),
        (["--data", "labels.txt"], "--data"),
        (["-o", "no/such/folder/f.png"], "--output"),
    ],
)
def test_chart_bad_input_one_line(
    extra: list[str], word: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["chart", "-o", str(tmp_path / "f.png"), "--resolution-mm", "5"]
    if extra[0] == "-o":
        argv = ["chart", "-o", str(tmp_path / extra[1]), "--resolution-mm", "5"]
    elif extra[0] == "--data":
        argv += ["--data", str(tmp_path / extra[1])]
    else:
        argv += extra
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err
    assert not (tmp_path / "f.png").exists()


def test_max_step_json_matches_the_closed_form(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["max-step", "--mu", "0.5", "--slope-deg", "10", "--policy", "centred"]
    assert main([*argv, "--direction", "down", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    ref = max_safe_step(0.5, 10.0, policy="centred", direction="down")
    assert row["step_m"] == pytest.approx(float(ref.step_m))
    assert row["com_m"] == pytest.approx(list(ref.com_m))
    assert row["binding"] == "friction+leg_length" and row["direction"] == "down"
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert f"{1e3 * float(max_safe_step(0.5, 10.0, policy='centred').step_m):.1f} mm" in text


def test_max_step_table_of_named_surfaces(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["max-step"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for name, mu in (("ice", 0.25), ("wood", 0.5), ("carpet", 0.9)):
        line = next(li for li in lines if li.startswith(name))
        assert f"{1e3 * float(max_safe_step(mu).step_m):.1f}" in line
    assert main(["max-step", "--surface", "tile=0.3", "rubber=1.1", "--slope-deg", "20"]) == 0
    out = capsys.readouterr().out
    assert "tile" in out and "none" in out and "friction angle" in out
    assert main(["max-step", "--surface", "tile=0.3", "--json", "--leg-max-mm", "400"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["step_m"] == pytest.approx(2 * 0.4 * 0.3 / np.sqrt(1 + 0.09))


@pytest.mark.parametrize(
    ("argv", "word"),
    [
        (["--mu", "0.2", "--slope-deg", "20"], "no safe step"),
        (["--mu", "-1"], "--mu"),
        (["--mu", "inf"], "--mu"),
        (["--mu", "0.5", "--slope-deg", "90"], "--slope-deg"),
        (["--mu", "0.5", "--slope-deg", "nan"], "--slope-deg"),
        (["--surface", "tile"], "--surface"),
        (["--surface", "tile=abc"], "--surface"),
        (["--surface", "tile=-2"], "mu[tile]"),
        (["--leg-min-mm", "300"], "--leg-min-mm"),
    ],
)
def test_max_step_bad_input_one_line(
    argv: list[str], word: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["max-step", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err and "Traceback" not in err
