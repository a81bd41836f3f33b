"""The paper's experiments: every method as a configuration of the same code, run in lockstep.

``run_method`` is the one entry point the benchmark suite calls: scene, method, robot count, seed in,
one ``MethodRun`` (the mission's metrics plus what the figures need: events and robot trails) out.
"""

from .methods import EXPERIMENT_METHODS, MethodRun, run_method

__all__ = ["EXPERIMENT_METHODS", "MethodRun", "run_method"]
