"""asyncscan: asynchronous collaborative multi-robot autoscanning (the command-line entry point)."""

__version__ = "0.1.0"
