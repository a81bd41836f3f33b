"""Committed completion checkpoints (a package so the ``*.pt`` package-data rule ships them)."""
