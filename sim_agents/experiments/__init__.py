"""The paper's experiments: every method as a configuration of the same code, run in lockstep.

``run_method`` is the one entry point the benchmark suite calls: scene, method, robot count, seed in,
one ``MethodRun`` (the mission's metrics plus what the figures need: events and robot trails) out.

The names are loaded on first use: the CLI reads the suite's tables (``suite``) to build its parser, and
a mistyped argument must not wait for the simulator to import.
"""

from typing import Any

__all__ = ["EXPERIMENT_METHODS", "MethodRun", "run_method"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from . import methods

        return getattr(methods, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
