"""``asyncscan center``: parsed flags -> settings -> the center process, stopped cleanly by SIGINT/TERM."""

from __future__ import annotations

import argparse
import signal
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from center.core.methods import AVAILABLE_METHODS, method_overrides, unavailable

from .errors import UsageError
from .lifecycle import watch_parent


def settings_from_args(args: argparse.Namespace, base: dict[str, Any] | None = None) -> Any:
    """Settings from the flags (and ``--config``); ``base`` (a resumed mission's stored settings) under them."""
    from center.settings import CenterSettings

    overrides: dict[str, Any] = {
        "mission_id": args.mission_id, "zenoh_mode": args.mode if args.mode != "peer" else None,
        "listen": args.listen or ([] if args.zenoh_config else None), "connect": args.connect,
        "zenoh_config": args.zenoh_config,
        "api_host": args.api_host, "api_port": args.api_port, "data_dir": args.data_dir,
        "method": args.method, "expected_robots": args.expected_robots, "time_scale": args.time_scale,
        "epoch": args.epoch, "ground_truth": args.ground_truth,
        "robot_ids": [r for r in args.robot_ids.split(",") if r] if args.robot_ids else None,
        "max_mission_s": args.max_sim_minutes * 60.0 if args.max_sim_minutes else None,
    }
    if args.no_api:
        overrides["api_enabled"] = False
    overrides = {k: v for k, v in overrides.items() if v is not None}
    try:
        if base is not None:
            if args.config:
                raise UsageError("--resume takes the stored settings; leave out --config")
            return CenterSettings(**{**base, **overrides})
        if args.config:
            if not Path(args.config).is_file():
                raise UsageError(f"config file not found: {args.config}")
            return CenterSettings.from_file(Path(args.config), **overrides)
        return CenterSettings(**overrides)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first.get("loc", ())) or "settings"
        raise UsageError(f"{loc}: {first.get('msg')}") from None
    except (ValueError, OSError) as exc:
        raise UsageError(str(exc)) from None


def center_command(args: argparse.Namespace) -> int:
    from center.persistence import ResumeError, StoreError

    base = None
    if args.resume:
        from center.runtime import stored_settings
        from protocol import ProtocolError, keys

        if args.mission_id and args.mission_id != args.resume:
            raise UsageError(f"--mission-id {args.mission_id} and --resume {args.resume} differ")
        try:
            keys.check_id(args.resume, "mission id")
            data_dir = Path(args.data_dir) if args.data_dir else Path("out")
            base = stored_settings(data_dir, args.resume)
        except (ProtocolError, ResumeError, StoreError, OSError) as exc:
            raise UsageError(str(getattr(exc, "detail", exc))) from None
        args.mission_id = args.resume
    settings = settings_from_args(args, base)
    if settings.method not in AVAILABLE_METHODS:
        raise UsageError(unavailable(settings.method))
    for key, value in method_overrides(settings.method).items():
        settings.mission_params.setdefault(key, value)
    if args.assigner:
        settings.mission_params["assigner"] = args.assigner
    from center.runtime import CenterRuntime

    try:
        runtime = CenterRuntime(settings, resume=bool(args.resume))
    except (ValueError, ResumeError, StoreError) as exc:
        raise UsageError(str(exc)) from None

    def stop(signum: int, frame: Any) -> None:
        runtime.stop_event.set()

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    if args.exit_with_parent:
        watch_parent(runtime.stop_event)
    try:
        return runtime.run()
    except OSError as exc:
        raise UsageError(str(exc)) from None
