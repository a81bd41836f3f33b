"""The ``train-completer`` sub-command's arguments, apart from the trainer.

Why a module of its own: the top-level CLI builds every sub-parser on each start, and the trainer imports
torch (seconds); a mistyped argument must get its one-line error at once.
"""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_OUT = Path("out/completion/pcn_small.pt")


def add_train_commands(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``train-completer`` on an argparse sub-parsers object."""
    p = subparsers.add_parser("train-completer", help="train the center's object completion network (CPU)")
    p.add_argument("--minutes", type=float, default=25.0, help="wall-clock budget incl. data (default 25)")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"checkpoint path (default {DEFAULT_OUT})")
    p.add_argument("--data-dir", type=Path, default=None, help="dataset cache folder (default <out>/../data)")
    return p
