"""The report in a real browser: headless Chromium loads every image, logs no error.

Needs the Debian packages ``chromium`` and ``chromium-driver`` (``tools/ensure_chromium.sh``
installs them; this test calls it once when they are missing) and the Python package
``selenium``. Skips, with the reason, only when the browser is still unavailable;
selenium is a declared test dependency, so a missing or broken install of it fails.
A screenshot of the page is saved next to the report (``report.png``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
ENSURE = Path(__file__).resolve().parents[2] / "tools" / "ensure_chromium.sh"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--window-size=1280,2000")


def _browser_available() -> str | None:
    """None when Chromium + chromedriver are installed, else the reason."""
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()) and ENSURE.exists():
        try:
            subprocess.run(["sh", str(ENSURE)], check=False, timeout=600,
                           capture_output=True)
        except (OSError, subprocess.SubprocessError):
            pass
    if not CHROMIUM.exists() or not CHROMEDRIVER.exists():
        return ("chromium / chromedriver not installed and tools/ensure_chromium.sh could "
                "not install them (Debian packages chromium chromium-driver)")
    return None


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    reason = _browser_available()
    if reason:
        pytest.skip(reason)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for f in FLAGS:
        opts.add_argument(f)
    profile = tmp_path_factory.mktemp("chromium-profile")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    drv.set_page_load_timeout(60)
    yield drv
    drv.quit()
    shutil.rmtree(profile, ignore_errors=True)


def check_report_in_browser(driver, report: Path, screenshot: Path) -> dict:
    """Open ``report``; return image sizes and console errors; save a screenshot."""
    driver.get(report.resolve().as_uri())
    driver.execute_script("return document.readyState")
    images = driver.execute_script(
        "return Array.from(document.images).map(i => "
        "({alt: i.alt, complete: i.complete, w: i.naturalWidth, h: i.naturalHeight}));")
    logs = driver.get_log("browser")
    errors = [e for e in logs if e.get("level") in ("SEVERE", "ERROR")]
    driver.save_screenshot(str(screenshot))
    return {"images": images, "errors": errors}


def test_report_loads_in_chromium(driver, tmp_path, metrics, figure_files):
    from robofdc.report import html as report_html
    report = report_html.write(tmp_path / "report.html", metrics, figure_files)
    shot = tmp_path / "report.png"
    res = check_report_in_browser(driver, report, shot)
    assert len(res["images"]) == len(report_html.FIGURES)
    for img in res["images"]:
        assert img["complete"] and img["w"] > 0 and img["h"] > 0, img
    assert res["errors"] == []
    assert shot.stat().st_size > 1000


def test_broken_image_is_detected(driver, tmp_path, metrics, figure_files):
    """The check itself works: a corrupt PNG gives naturalWidth 0."""
    from robofdc.report import html as report_html
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot a png")
    figs = dict(figure_files)
    figs["fig02_normal_vs_faulty.png"] = bad
    report = report_html.write(tmp_path / "report.html", metrics, figs)
    res = check_report_in_browser(driver, report, tmp_path / "bad.png.shot.png")
    assert any(img["w"] == 0 for img in res["images"])


@pytest.mark.skipif(not os.environ.get("ROBOFDC_REPORT"),
                    reason="set ROBOFDC_REPORT=DIR/report.html to check a real report")
def test_real_report_loads(driver, tmp_path):
    """A report written by ``robofdc reproduce`` (path in ``$ROBOFDC_REPORT``)."""
    report = Path(os.environ["ROBOFDC_REPORT"])
    res = check_report_in_browser(driver, report, tmp_path / "real_report.png")
    assert res["images"] and all(i["w"] > 0 for i in res["images"]), res["images"]
    assert res["errors"] == []
