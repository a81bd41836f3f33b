"""Print the configuration reference of README.md (Markdown) from the code, so that it cannot drift.

    .venv/bin/python scripts/settings_table.py            # print it
    .venv/bin/python scripts/settings_table.py --write    # replace it in README.md (between the markers)

Tables: the center's settings (``CenterSettings``: default and environment variable), the flags of
``asyncscan center``, ``agent`` and ``router``, and the TOML tables ``[mission]``, ``[agent]`` and
``[ros2]``. Descriptions are the attribute docstrings in the source.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def attribute_docs(cls: type) -> dict[str, str]:
    """The string literal right after each annotated attribute of a class (its attribute docstring)."""
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) \
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def _cell(value: Any) -> str:
    text = "" if value is None else str(value)
    return text.replace("|", "\\|").replace("\n", " ")


def _default(value: Any) -> str:
    if value is None:
        return "(none)"
    if isinstance(value, str):
        return f"`{value!r}`" if value == "" else f"`{value}`"
    if isinstance(value, list | tuple) and not value:
        return "(empty)"
    return f"`{value}`"


def center_settings_table() -> str:
    from center.settings import CenterSettings

    docs = attribute_docs(CenterSettings)
    prefix = CenterSettings.model_config.get("env_prefix", "")
    rows = ["| setting | default | environment | meaning |", "| --- | --- | --- | --- |"]
    for name, field in CenterSettings.model_fields.items():
        default = field.default_factory() if field.default_factory else field.default  # type: ignore[call-arg]
        rows.append(f"| `{name}` | {_default(default)} | `{prefix}{name.upper()}` | {_cell(docs.get(name, ''))} |")
    return "\n".join(rows)


def _subparser(name: str) -> argparse.ArgumentParser:
    from asyncscan.cli import build_parser

    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


CENTER_FLAG_SETTING = {"mode": "zenoh_mode", "max_sim_minutes": "max_mission_s", "no_api": "api_enabled"}
"""``asyncscan center`` flags whose setting has another name (the others share theirs)."""


def flags_table(command: str) -> str:
    """A subcommand's flags; for ``center``, a flag without a default of its own names its setting."""
    settings: set[str] = set()
    if command == "center":
        from center.settings import CenterSettings

        settings = set(CenterSettings.model_fields)
    rows = ["| flag | default | meaning |", "| --- | --- | --- |"]
    parser = _subparser(command)
    for action in parser._actions:
        if not action.option_strings or action.dest == "help":
            continue
        flag = ", ".join(f"`{o}`" for o in action.option_strings)
        setting = CENTER_FLAG_SETTING.get(action.dest, action.dest)
        if action.required:
            default = "(required)"
        elif setting in settings and action.default in (None, False, "peer"):
            default = f"setting `{setting}`"
        elif isinstance(action, argparse._StoreTrueAction):
            default = "off"
        else:
            default = _default(action.default)
        meaning = action.help or ""
        if action.choices:
            meaning = (meaning + "; " if meaning else "") + "one of " + ", ".join(map(str, action.choices))
        rows.append(f"| {flag} | {default} | {_cell(meaning)} |")
    return "\n".join(rows)


def dataclass_table(cls: type) -> str:
    docs = attribute_docs(cls)
    rows = ["| key | default | meaning |", "| --- | --- | --- |"]
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        rows.append(f"| `{f.name}` | {_default(default)} | {_cell(docs.get(f.name, ''))} |")
    return "\n".join(rows)


BEGIN = "<!-- settings_table.py: begin (generated, do not edit) -->"
END = "<!-- settings_table.py: end -->"
README = Path(__file__).resolve().parents[1] / "README.md"


def generated() -> str:
    """The whole reference, as it goes between the README markers."""
    from agent.drivers.ros2_params import Ros2Params
    from agent.params import AgentParams
    from center.core.params import MissionParams

    sections = [
        ("Center settings (`asyncscan center --config FILE.toml|json`, environment, flags)",
         "Precedence: flags, then the config file, then `ASYNCSCAN_*` environment variables, then the default.",
         center_settings_table()),
        ("`asyncscan center` flags", "", flags_table("center")),
        ("`asyncscan agent` flags", "", flags_table("agent")),
        ("`asyncscan router` flags", "", flags_table("router")),
        ("`[mission]` (center and `asyncscan run --config`)", "`center/core/params.py`", dataclass_table(MissionParams)),
        ("`[agent]` (`asyncscan agent|run --config`)", "`agent/params.py`", dataclass_table(AgentParams)),
        ("`[ros2]` (`asyncscan agent --driver ros2 --config`)", "`agent/drivers/ros2_params.py`",
         dataclass_table(Ros2Params)),
    ]
    out = []
    for title, note, table in sections:
        out += [f"#### {title}", ""] + ([note, ""] if note else []) + [table, ""]
    return "\n".join(out).rstrip()


def main(argv: list[str]) -> int:
    text = generated()
    if "--write" not in argv:
        print(text)
        return 0
    readme = README.read_text()
    if BEGIN not in readme or END not in readme:
        print(f"README.md has no {BEGIN} ... {END} markers", file=sys.stderr)
        return 1
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    README.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
