"""`scene` sub-commands for the `asyncscan` CLI: `scene generate` and `scene info`.

Designed to be mounted by the top-level CLI::

    sub = parser.add_subparsers(dest="command")
    add_scene_commands(sub)             # adds "scene" with its own sub-commands
    ...
    if args.command == "scene":
        return run_scene_command(args)

Exit codes: 0 ok, 2 bad arguments / configuration / unreadable scene (one line on stderr).
Output on stdout is a single JSON line so scripts can consume it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from .model import SceneError

EXIT_OK = 0
EXIT_BAD_INPUT = 2



def add_scene_commands(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register `scene generate` and `scene info` on an argparse sub-parsers object."""
    scene = subparsers.add_parser("scene", help="generate or inspect simulated scenes")
    scene_sub = scene.add_subparsers(dest="scene_command", metavar="{generate,info}")
    gen = scene_sub.add_parser("generate", help="generate a furnished apartment scene folder")
    gen.add_argument("--size", default="medium", help="small | medium | large | xlarge (default medium)")
    gen.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    gen.add_argument("-o", "--output", required=True, type=Path, help="output scene folder")
    gen.add_argument("--plan", dest="plan", action=argparse.BooleanOptionalAction, default=True,
                     help="also write floor_plan.png (default on)")
    info = scene_sub.add_parser("info", help="print a JSON summary of a scene folder")
    info.add_argument("directory", type=Path, help="scene folder")
    return scene


def _summary(scene: Any, path: Path) -> dict[str, Any]:
    grid = scene.ground_truth()
    return {
        "path": str(path),
        "name": scene.name,
        "size_class": scene.size_class,
        "seed": scene.seed,
        "area_m2": round(scene.floor_area_m2(), 2),
        "reachable_m2": round(grid.reachable_area_m2(), 2),
        "rooms": len(scene.rooms),
        "objects": len(scene.objects),
        "categories": scene.categories(),
        "triangles": int(len(scene.triangles)),
        "start_poses": int(len(scene.start_poses)),
    }


def run_scene_command(args: argparse.Namespace) -> int:
    """Execute a parsed `scene ...` command; returns the process exit code."""
    from .generator import SIZE_CLASSES, generate_scene

    command = getattr(args, "scene_command", None)
    try:
        if command == "generate":
            if args.size not in SIZE_CLASSES:
                raise SceneError(f"--size must be one of {', '.join(SIZE_CLASSES)}, got {args.size!r}")
            if args.output.exists() and not args.output.is_dir():
                raise SceneError(f"output {args.output} exists and is not a folder")
            start = time.perf_counter()
            scene = generate_scene(args.size, args.seed)
            args.output.mkdir(parents=True, exist_ok=True)
            scene.save(args.output)
            if args.plan:
                from .floor_plan import render_floor_plan

                render_floor_plan(scene, args.output / "floor_plan.png")
            summary = _summary(scene, args.output)
            summary["seconds"] = round(time.perf_counter() - start, 3)
            print(json.dumps(summary))
            return EXIT_OK
        if command == "info":
            from .model import Scene

            scene = Scene.load(args.directory)
            print(json.dumps(_summary(scene, args.directory)))
            return EXIT_OK
        raise SceneError("expected a sub-command: scene generate | scene info")
    except (SceneError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (`python -m sim_agents.scenes.cli scene generate ...`)."""
    parser = argparse.ArgumentParser(prog="asyncscan")
    sub = parser.add_subparsers(dest="command")
    add_scene_commands(sub)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return EXIT_BAD_INPUT if exc.code else EXIT_OK
    if args.command != "scene":
        parser.print_usage(sys.stderr)
        return EXIT_BAD_INPUT
    return run_scene_command(args)


if __name__ == "__main__":
    raise SystemExit(main())
