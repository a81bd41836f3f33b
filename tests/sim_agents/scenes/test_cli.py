from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from sim_agents.scenes import Scene, add_scene_commands, run_scene_command
from sim_agents.scenes.cli import main


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="asyncscan")
    add_scene_commands(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


def test_generate_writes_folder_and_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "scene"
    rc = run_scene_command(_parse(["scene", "generate", "--size", "small", "--seed", "2", "-o", str(out)]))
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip())
    assert summary["path"] == str(out) and summary["area_m2"] < 230
    assert summary["rooms"] >= 4 and summary["objects"] > 10 and len(summary["categories"]) >= 8
    for name in ("mesh.ply", "labels.npz", "scene.json", "floor_plan.png"):
        assert (out / name).is_file()
    assert len(list((out / "gt").glob("*.npy"))) == summary["objects"]
    assert Scene.load(out).seed == 2
    assert run_scene_command(_parse(["scene", "info", str(out)])) == 0
    info = json.loads(capsys.readouterr().out.strip())
    assert info["objects"] == summary["objects"] and info["area_m2"] == summary["area_m2"]


def test_no_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "np"
    assert main(["scene", "generate", "--size", "small", "--seed", "3", "-o", str(out), "--no-plan"]) == 0
    assert (out / "scene.json").is_file() and not (out / "floor_plan.png").exists()


def test_bad_size_returns_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = run_scene_command(_parse(["scene", "generate", "--size", "huge", "-o", str(tmp_path / "x")]))
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert "--size" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_info_on_bad_folder_returns_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_scene_command(_parse(["scene", "info", str(tmp_path / "missing")])) == 2
    assert "does not exist" in capsys.readouterr().err


def test_missing_subcommand_returns_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scene"]) == 2
    assert main(["scene", "generate"]) == 2  # -o is required
