"""README.md's configuration reference is what ``scripts/settings_table.py`` generates from the code."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _script():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("settings_table", ROOT / "scripts" / "settings_table.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_reference_is_up_to_date() -> None:
    script = _script()
    readme = (ROOT / "README.md").read_text()
    part = readme.split(script.BEGIN, 1)[1].split(script.END, 1)[0].strip()
    assert part == script.generated(), (
        "README.md's configuration reference is stale: run `.venv/bin/python scripts/settings_table.py --write`")


def test_every_setting_and_flag_is_listed() -> None:
    from center.settings import CenterSettings

    text = _script().generated()
    for name in CenterSettings.model_fields:
        assert f"`ASYNCSCAN_{name.upper()}`" in text
    for flag in ("--robot-id", "--driver", "--listen", "--zenoh-config", "--api-host"):
        assert f"`{flag}`" in text
