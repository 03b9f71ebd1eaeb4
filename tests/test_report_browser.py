"""The HTML report of ``acqsim analyze --html`` in a real browser (headless Chromium).

Slow (it starts a browser): ``python -m pytest -m slow tests/test_report_browser.py``;
``.ci/run`` installs Debian's ``chromium`` and ``chromium-driver`` when they are absent.
Checks: no console errors, every image loaded (natural width > 0), the tables present,
nothing wider than the viewport at 1280 px and at a phone's 390 px, and a screenshot of
each kept under the test's temporary directory (its path is printed).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from paths import MEDIUM

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from acqsim.cli import main

    root = tmp_path_factory.mktemp("report")
    run_dir = root / "run"
    assert (
        main(
            [
                "run",
                str(MEDIUM),
                "--trials",
                "20",
                "--seed",
                "4",
                "--workers",
                "1",
                "--quiet",
                "--out",
                str(run_dir),
            ]
        )
        == 0
    )
    html = root / "report.html"
    assert main(["analyze", str(run_dir), "--html", str(html)]) == 0
    return html


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    from selenium import webdriver

    if not (Path(CHROMIUM).exists() and Path(DRIVER).exists()):
        pytest.fail(
            f"Chromium and its driver are needed: {CHROMIUM}, {DRIVER} (apt-get install chromium chromium-driver)"
        )
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}",
    ):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = webdriver.ChromeService(executable_path=DRIVER)
    drv = webdriver.Chrome(options=opts, service=service)
    yield drv
    drv.quit()


@pytest.mark.parametrize("width", [1280, 390])
def test_report_renders_in_chromium(report: Path, browser, width: int, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    browser.set_window_size(width, 900)
    browser.get(report.as_uri())
    errors = [e for e in browser.get_log("browser") if e.get("level") == "SEVERE"]
    assert errors == []
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.complete, i.naturalWidth]);"
    )
    assert images, "the report has no image"
    assert all(done and w > 0 for done, w in images), images
    tables = browser.execute_script("return document.querySelectorAll('table').length;")
    assert tables >= 1
    # every image inside its own source data (self-contained: no external request)
    sources = browser.execute_script(
        "return Array.from(document.images).map(i => i.src.slice(0, 5));"
    )
    assert all(s == "data:" for s in sources)
    inner = browser.execute_script("return window.innerWidth;")
    scroll = browser.execute_script("return document.documentElement.scrollWidth;")
    assert scroll <= inner, f"page {scroll} px wide in a {inner} px viewport"
    shot = tmp_path / f"report-{width}px.png"
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 10_000
    print(f"screenshot: {shot}")
