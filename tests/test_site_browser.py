"""slewbench site in a real browser (``pytest -m browser``; .ci/run runs it).

Headless Chromium, driven by selenium through the system's chromedriver (Debian's
``chromium`` and ``chromium-driver``; selenium-manager is never asked to download one), over
a site built from a small run and a small leaderboard (two library cases, two laws, their
histories re-simulated): the index loads with no console error, sorting a column reorders the
rows (and again the other way), a law link and a case link open pages whose plots have
loaded (``naturalWidth > 0``), every page type renders without a console error, and a
screenshot of each page type, at laptop and at phone width, is saved in the test's
temporary directory. Without chromium, chromedriver or selenium the tests skip and say
which is missing; with ``SLEWBENCH_REQUIRE_BROWSER=1`` (as .ci/run sets) they fail instead.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which(
    "google-chrome")


def _skip_reason():
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[browser]')"
    if not CHROMIUM:
        return "chromium is not installed (apt-get install chromium chromium-driver)"
    if not Path(CHROMEDRIVER).is_file():
        return "chromedriver is not installed (apt-get install chromium-driver)"
    return None


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    reason = _skip_reason()
    if reason and os.environ.get("SLEWBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"SLEWBENCH_REQUIRE_BROWSER is set and {reason}")  # CI must run it
    if reason:
        pytest.skip(reason)
    from benchmark.cli import main
    from benchmark.report.site import build_site

    base = tmp_path_factory.mktemp("browser")
    run = base / "run"
    assert main(["run", "spherical-rest", "--laws", "lagrange,osculating", "--out",
                 str(run)]) == 0
    board = base / "board"
    assert main(["leaderboard", "--only", "lib-analytic-spherical-01,lib-analytic-principal-01",
                 "--laws", "lagrange,osculating", "--workers", "1", "--no-progress",
                 "--out", str(board)]) == 0
    out = base / "site"
    build_site([board, run], out, workers=1, cache_dir=base / "histories")
    return out


@pytest.fixture(scope="module")
def driver(site):
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--disable-extensions", "--allow-file-access-from-files"):
        options.add_argument(arg)
    if CHROMIUM:
        options.binary_location = CHROMIUM
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    d.set_window_size(1280, 900)
    yield d
    d.quit()


def _open(driver, path):
    driver.get(Path(path).resolve().as_uri())
    driver.execute_script("return document.readyState")


def _console_errors(driver):
    return [e for e in driver.get_log("browser") if e.get("level") in ("SEVERE", "ERROR")]


def _images_loaded(driver):
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, 20).until(lambda d: d.execute_script(
        "return Array.from(document.images).every(i => i.complete)"))
    return driver.execute_script(
        "return Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth])")


def _screenshot(driver, tmp_path, name):
    for width, label in ((1280, "laptop"), (390, "phone")):
        driver.set_window_size(width, 900)
        height = driver.execute_script("return document.documentElement.scrollHeight")
        driver.set_window_size(width, min(int(height), 6000))
        path = tmp_path / f"{name}-{label}.png"
        assert driver.save_screenshot(str(path)) and path.stat().st_size > 0
    driver.set_window_size(1280, 900)


def _column(driver, table, col):
    return driver.execute_script(
        "var t = arguments[0], c = arguments[1];"
        "return Array.from(t.tBodies[0].rows).map(r => r.cells[c].textContent.trim());",
        table, col)


def test_index_sorting_law_and_case_pages(site, driver, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    _open(driver, site / "index.html")
    assert _console_errors(driver) == []
    assert "Leaderboard" in driver.title
    table = driver.find_element(By.ID, "cases-matrix")
    heads = table.find_elements(By.CSS_SELECTOR, "thead th")
    col = next(i for i, h in enumerate(heads) if h.text.startswith("J*"))
    before = _column(driver, table, col)
    heads[col].find_element(By.TAG_NAME, "button").click()
    ascending = _column(driver, table, col)
    assert [float(x) for x in ascending] == sorted(float(x) for x in before)
    assert heads[col].get_attribute("aria-sort") == "ascending"
    # the keyboard reaches the same button: Enter sorts the other way
    heads[col].find_element(By.TAG_NAME, "button").send_keys(Keys.ENTER)
    descending = _column(driver, table, col)
    assert descending == ascending[::-1] or [float(x) for x in descending] == sorted(
        (float(x) for x in before), reverse=True)
    assert heads[col].get_attribute("aria-sort") == "descending"
    assert len(set(before)) > 1 and ascending != descending
    images = _images_loaded(driver)
    assert images and all(w > 0 for _, w in images), images
    _screenshot(driver, tmp_path, "leaderboard")

    driver.find_element(By.CSS_SELECTOR, "a[href='laws/lagrange.html']").click()
    assert driver.current_url.endswith("laws/lagrange.html")
    images = _images_loaded(driver)
    assert images and all(w > 0 for _, w in images), images
    assert _console_errors(driver) == []
    _screenshot(driver, tmp_path, "law")

    driver.find_element(By.CSS_SELECTOR, "a[href$='cases/lib-analytic-spherical-01.html']").click()
    assert driver.current_url.endswith("cases/lib-analytic-spherical-01.html")
    images = _images_loaded(driver)
    assert any("case-lib-analytic-spherical-01" in src for src, _ in images)
    assert all(w > 0 for _, w in images), images
    assert _console_errors(driver) == []
    _screenshot(driver, tmp_path, "case")


def test_every_page_renders_without_console_errors(site, driver, tmp_path):
    pages = sorted(site.rglob("*.html"))
    assert len(pages) >= 8
    for page in pages:
        _open(driver, page)
        assert _console_errors(driver) == [], page
        images = _images_loaded(driver)
        assert all(w > 0 for _, w in images), (page, images)
    for rel, name in (("cases/spherical-rest.html", "case-of-a-run"),
                      ("cases/index.html", "cases"), ("laws/index.html", "laws"),
                      ("about.html", "about")):
        _open(driver, site / rel)
        _screenshot(driver, tmp_path, name)
    assert len(list(tmp_path.glob("*.png"))) == 8
