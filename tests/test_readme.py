"""The README's Python API example runs as written, and its set-up commands are the CI's."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(f"## {title}")
    end = README.find("\n## ", start + 1)
    return README[start : end if end >= 0 else None]


def test_python_api_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (block,) = re.findall(r"```python\n(.*?)```", _section("Python API"), flags=re.S)
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})
    assert (tmp_path / "out" / "wood" / "joints_naoqi.json").is_file()
    # The verification snippet reads a joints.csv from the working folder: that run's.
    (verify_block,) = [
        b
        for b in re.findall(r"```python\n(.*?)```", README, flags=re.S)
        if "from slipplan.verification.verify import verify" in b
    ]
    (tmp_path / "joints.csv").write_bytes((tmp_path / "out" / "wood" / "joints.csv").read_bytes())
    names: dict[str, object] = {}
    exec(compile(verify_block, "README.md", "exec"), names)
    assert names["report"].verified  # type: ignore[attr-defined]


def test_planning_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The "Planning: problem files" snippet defines every name it uses and runs as written;
    # the shifted warm start of the receding-horizon re-plan needs fewer iterations than a cold
    # solve of the same re-plan (flat_wood under NAO's wrench default: 27 against 30).
    (block,) = re.findall(r"```python\n(.*?)```", _section("Planning: problem files"), flags=re.S)
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    monkeypatch.chdir(tmp_path)
    names: dict[str, object] = {}
    exec(compile(block, "README.md", "exec"), names)
    assert (tmp_path / "plan.json").is_file()
    import dataclasses

    from slipplan.planner import plan

    replan = dataclasses.replace(
        names["problem"], start=names["measured"], steps=names["steps_left"]
    )  # type: ignore[type-var]
    assert names["nxt"].iterations < plan(replan).iterations  # type: ignore[attr-defined]


def test_readme_starts_with_exactly_two_setup_commands() -> None:
    first = re.search(r"```bash\n(.*?)```", README, flags=re.S)
    assert first is not None and README.index(first.group(0)) < README.index("\n## ")
    commands = [line for line in first.group(1).splitlines() if line.strip()]
    assert len(commands) == 2
    assert "slipplan run" in commands[0] and "pytest" in commands[1]
    assert "sed -n 2p" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
