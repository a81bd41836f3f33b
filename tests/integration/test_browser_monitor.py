"""The web monitor in a real headless Chromium during a real distributed mission of four robots.

The page must load with nothing from outside the center, show four robot markers, move them, and
show the explored area rising; a screenshot is kept (in the test's tmp dir, and in
``$ASYNCSCAN_SCREENSHOT_DIR`` when set). Chromium and its driver come from Debian's packages
(``scripts/install.sh``); without them the test skips, except in CI (``CI=true``), where it fails.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.slow

CHROMIUM = os.environ.get("ASYNCSCAN_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("ASYNCSCAN_CHROMEDRIVER", "/usr/bin/chromedriver")


def _missing_browser() -> str | None:
    """Why the browser test cannot run here, or None."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[test]')"
    for path, package in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            return f"{path} not found (apt-get install {package}, or run scripts/install.sh)"
    return None


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[Any]:
    """Headless Chromium through Debian's chromedriver (no driver download: both paths are given)."""
    reason = _missing_browser()
    if reason is not None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"the browser test must run in CI: {reason}")
        pytest.skip(reason)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--window-size=1440,1180", "--disable-extensions", "--no-first-run",
                 f"--user-data-dir={tmp_path / 'chromium-profile'}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()


def _wait(what: str, condition: Callable[[], Any], timeout_s: float, mission: Any) -> Any:
    """Poll ``condition`` until truthy; fail with the mission's log when the deadline passes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        if mission.proc.poll() is not None:
            break
        time.sleep(0.25)
    raise AssertionError(f"timed out waiting for {what}; mission log:\n{mission.log()[-5000:]}")


def _markers(driver: Any) -> dict[str, tuple[float, float]]:
    rows = driver.execute_script(
        "return [...document.querySelectorAll('#robot-layer g.robot')]"
        ".map(g => [g.dataset.robotId, +g.dataset.x, +g.dataset.y]);")
    return {rid: (x, y) for rid, x, y in rows}


def _explored_m2(driver: Any) -> float:
    text = driver.execute_script("return document.getElementById('explored-m2').textContent;")
    try:
        return float(text)
    except (TypeError, ValueError):
        return 0.0


def test_monitor_shows_the_mission_live(distributed_mission, browser, tmp_path: Path) -> None:
    mission = distributed_mission(robots=4)
    mission.wait_for_api()
    browser.get(f"{mission.api_url}/")
    assert browser.title == "asyncscan monitor"

    first = _wait("four robot markers", lambda: (m := _markers(browser)) and len(m) >= 4 and m, 60, mission)
    assert set(first) >= {"r0", "r1", "r2", "r3"}
    area0 = _explored_m2(browser)
    _wait("a robot marker to move",
          lambda: any(abs(x - first[r][0]) + abs(y - first[r][1]) > 0.05 for r, (x, y) in _markers(browser).items()
                      if r in first), 45, mission)
    _wait("the explored area to rise", lambda: _explored_m2(browser) > area0 + 1.0, 45, mission)
    _wait("a task-flow trigger in the list",
          lambda: browser.execute_script("return document.querySelectorAll('#trigger-list li').length") > 0,
          20, mission)

    shot = tmp_path / "monitor.png"
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
    if os.environ.get("ASYNCSCAN_SCREENSHOT_DIR"):
        out = Path(os.environ["ASYNCSCAN_SCREENSHOT_DIR"])
        out.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, out / "monitor.png")

    base = mission.api_url + "/"
    resources = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name);")
    assert resources and all(name.startswith(base) for name in resources), resources
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
    assert mission.proc.poll() is None, "the mission ended before the monitor was checked"

    # Ctrl-C stops the mission cleanly and keeps what it has (the run was started with SIGINT ignored)
    t0 = time.monotonic()
    assert mission.stop(timeout_s=30) == 130, mission.log()[-3000:]
    assert time.monotonic() - t0 < 30
    metrics = json.loads((mission.out_dir / "metrics.json").read_text())
    assert metrics["end_reason"] == "center stopped" and metrics["explored_fraction"] > 0
