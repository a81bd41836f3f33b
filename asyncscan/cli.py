"""``asyncscan`` command line: run, center, agent, scene, solve, bench. Flag parsing lives here only.

Exit codes (DESIGN.md): 0 success, 1 failed mission, 2 bad arguments or configuration (one line on
stderr).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Sequence
from typing import NoReturn

from .errors import UsageError

METHODS = ("ours", "dong", "nbo1", "nbo4", "nosw-3e1r", "nosw-2e2r", "nosw-1e3r", "nore", "noex", "noflow")
ASSIGNER_NAMES = ("mdmtsp", "nearest")
DEFAULT_ASSIGNER = "mdmtsp"
DEFAULT_RUN_TIME_SCALE = 3.0
"""``asyncscan run``'s simulated seconds per wall second. The center fuses scans and plans in one Python thread
(about 0.27 s of CPU per simulated second on a medium mission); at 5x it fell behind four simulated robots
on a 2-core machine (medium seed 0: eight stalls of 12-77 simulated seconds, the robots idle 39 % of the
time, T-C 5.9 min against 4.0 in lockstep), at 3x it nearly kept up (0-2 stalls of 11-25 s, T-C 3.5-4.4 min)
in about the same wall time (BENCHMARKS.md, "the README's mission and its time scale")."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number: {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 1 <= value <= 64:
        raise argparse.ArgumentTypeError(f"must be between 1 and 64: {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= value < 2**31:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2^31): {text!r}")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port out of range: {text!r}")
    return value


def _add_zenoh_flags(p: argparse.ArgumentParser, listen_default: list[str], connect_default: list[str]) -> None:
    """The Zenoh flags shared by ``center`` and ``agent`` (one place, as zenoh-python's examples do)."""
    g = p.add_argument_group("zenoh")
    g.add_argument("--mode", choices=("peer", "client", "router"), default="peer", help="zenoh session mode")
    g.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                   help=f"endpoint to listen on (repeatable; default "
                   f"{', '.join(listen_default) + ', none in client mode' if listen_default else 'none'})")
    g.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                   help=f"endpoint to connect to (repeatable; default {connect_default or 'none'})")
    g.add_argument("--zenoh-config", default=None, metavar="FILE", help="a zenoh JSON5 config file")
    p.set_defaults(_listen_default=listen_default, _connect_default=connect_default)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="asyncscan", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="a whole simulated mission: center + simulated robots")
    run.add_argument("--lockstep", action="store_true",
                     help="one process on a virtual clock, deterministic by seed (no Zenoh)")
    run.add_argument("--scene-size", choices=("small", "medium", "large", "xlarge"), default="medium")
    run.add_argument("--scene", default=None, metavar="DIR", help="a saved scene folder instead of generating one")
    run.add_argument("--seed", type=_seed, default=0)
    run.add_argument("--robots", type=_count, default=4)
    run.add_argument("--method", choices=METHODS, default="ours")
    run.add_argument("--assigner", choices=ASSIGNER_NAMES, default=DEFAULT_ASSIGNER,
                     help=f"task assignment each planning round (default {DEFAULT_ASSIGNER})")
    run.add_argument("--time-scale", type=_positive_float, default=DEFAULT_RUN_TIME_SCALE,
                     help="simulated seconds per wall second in distributed runs (default "
                          f"{DEFAULT_RUN_TIME_SCALE:g}; the run warns when the center falls behind)")
    run.add_argument("--out", default="out", metavar="DIR", help="missions are written to DIR/<mission-id>/")
    run.add_argument("--mission-id", default=None)
    run.add_argument("--api-port", type=_port, default=8000)
    run.add_argument("--zenoh-port", type=_port, default=7447)
    run.add_argument("--max-sim-minutes", type=_positive_float, default=120.0)
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--config", default=None, metavar="FILE", help="TOML with [mission], [exploration], [agent]")

    center = sub.add_parser("center", help="the control center process")
    center.add_argument("--mission-id", default=None)
    center.add_argument("--config", default=None, metavar="FILE", help="center settings (TOML or JSON)")
    _add_zenoh_flags(center, ["tcp/127.0.0.1:7447"], [])
    center.add_argument("--api-host", default=None)
    center.add_argument("--api-port", type=_port, default=None)
    center.add_argument("--no-api", action="store_true")
    center.add_argument("--data-dir", default=None, metavar="DIR")
    center.add_argument("--resume", default=None, metavar="ID", help="resume a persisted mission")
    center.add_argument("--method", choices=METHODS, default=None)
    center.add_argument("--assigner", choices=ASSIGNER_NAMES, default=None)
    center.add_argument("--expected-robots", type=int, default=None)
    center.add_argument("--robot-ids", default=None, metavar="ID,ID,...",
                        help="the roster; messages from other robot ids are rejected")
    center.add_argument("--time-scale", type=_positive_float, default=None)
    center.add_argument("--epoch", type=float, default=None, help="unix time of simulated t = 0")
    center.add_argument("--ground-truth", default=None, metavar="NPZ", help="reachable free area, for metrics")
    center.add_argument("--max-sim-minutes", type=_positive_float, default=None)
    center.add_argument("--exit-with-parent", action="store_true",
                        help="stop when the launching process dies (asyncscan run uses it)")

    agent = sub.add_parser("agent", help="the robot-side agent process")
    agent.add_argument("--robot-id", required=True,
                       help="this robot's id; 'auto' claims the lowest free r0, r1, ... of the mission "
                            "(its number k is then the default --start-index and is added to --seed)")
    agent.add_argument("--mission-id", default="mission", help="the same as the center's")
    agent.add_argument("--driver", choices=("sim", "ros2"), default="sim",
                       help="sim: a simulated body in --scene; ros2: a Nav2 robot (needs a sourced ROS 2)")
    _add_zenoh_flags(agent, [], ["tcp/127.0.0.1:7447"])
    agent.add_argument("--scene", default=None, metavar="DIR", help="scene folder (sim driver)")
    agent.add_argument("--start-index", type=int, default=None, help="which of the scene's start poses")
    agent.add_argument("--start-pose", default=None, metavar="X,Y,THETA", help="sim driver: instead of --start-index")
    agent.add_argument("--seed", type=_seed, default=0, help="sim driver: sensor noise seed")
    agent.add_argument("--time-scale", type=_positive_float, default=1.0,
                       help="simulated seconds per wall second (1 on a real robot)")
    agent.add_argument("--epoch", type=float, default=None, help="unix time of simulated t = 0 (default: now)")
    agent.add_argument("--config", default=None, metavar="FILE", help="TOML with [agent], [sim] and [ros2] tables")
    agent.add_argument("--buffer-dir", default=None, metavar="DIR",
                       help="where scans wait while the center is unreachable (default: the temp folder)")
    agent.add_argument("--exit-with-parent", action="store_true",
                       help="stop when the launching process dies (asyncscan run uses it)")

    from .router_cmd import add_router_command

    add_router_command(sub)
    from sim_agents.scenes.cli import add_scene_commands

    add_scene_commands(sub)
    from center.assignment.cli import add_solve_commands

    add_solve_commands(sub)
    from sim_agents.completion_cli import add_train_commands

    add_train_commands(sub)
    from .bench_cmd import add_bench_command

    add_bench_command(sub, _count, _seed, _positive_float)
    return parser


def _setup_logging(verbose: int) -> None:
    level = logging.WARNING if verbose == 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")


HARD_EXIT_COMMANDS = frozenset({"center", "agent", "router"})
"""Commands that end their process without the interpreter's teardown (``lifecycle.exit_now``)."""


def run_module() -> None:
    """``python -m asyncscan``: :func:`main`, then the exit status (at once for the long-running commands)."""
    parser = build_parser()
    args = parser.parse_args()
    code = _run(parser, args)
    if args.command in HARD_EXIT_COMMANDS:
        from .lifecycle import exit_now

        exit_now(code)
    sys.exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    return _run(parser, parser.parse_args(argv))


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _setup_logging(args.verbose)
    try:
        if args.command == "run":
            from .run_cmd import run_command

            return run_command(args)
        if args.command == "center":
            from .center_cmd import center_command

            return center_command(args)
        if args.command == "agent":
            from .agent_cmd import agent_command

            return agent_command(args)
        if args.command == "router":
            from .router_cmd import router_command

            return router_command(args)
        if args.command == "scene":
            from sim_agents.scenes.cli import run_scene_command

            return run_scene_command(args)
        if args.command == "train-completer":
            from sim_agents.completion_training import run_train_command

            return run_train_command(args)
        if args.command == "bench":
            from .bench_cmd import bench_command

            return bench_command(args)
        if args.command == "solve":
            from center.assignment.cli import run_solve_command

            return run_solve_command(args)
    except UsageError as exc:
        print(f"asyncscan {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    parser.error(f"unknown command {args.command}")


if __name__ == "__main__":
    sys.exit(main())
