"""Errors the CLI turns into exit code 2 with a one-line message."""


class UsageError(Exception):
    """Bad arguments or configuration."""
