"""The viewer's size and speed (snake-cosim view): the page of a 20 s run at h = 0.01 s against
its CSV, the time from opening the page in headless Chromium to its first frame, playback's
frames a second with four plots shown, and a 600 s run's page (its size, its first frame).

The browser is Debian's Chromium driven by its chromedriver through selenium (the test extra);
without them the browser's figures are not measured (``None``)."""
from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from .common import stats

#: Chromium's flags for a headless run on a closed network (no background connections) at a
#: device scale of 1 (a CSS pixel is a screenshot pixel)
CHROMIUM_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--force-device-scale-factor=1", "--window-size=1400,1000")


def browser_available() -> bool:
    """Whether Debian's chromium and chromedriver are installed (and selenium to drive them)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return False
    return bool(shutil.which("chromium") and shutil.which("chromedriver"))


def headless_chromium(profile: Path):
    """A selenium driver of headless Chromium with a new profile in ``profile``."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for arg in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)


def open_page(driver, page: Path, timeout: float = 60.0) -> float:
    """Open ``page`` from file:// and wait for its first frame; the page's own time from the
    start of its navigation to that frame [ms]."""
    driver.get(page.resolve().as_uri())
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if driver.execute_script("return document.body.dataset.ready === '1'"):
            return float(driver.execute_script("return window.snakeViewer.firstFrameMs"))
        time.sleep(0.02)
    raise TimeoutError(f"{page} drew no first frame in {timeout:g} s")


def playback_fps(driver, seconds: float = 2.0) -> float:
    """Frames a second the page draws while it plays at 1x."""
    frames = driver.execute_script("window.snakeViewer.setSpeed(1); window.snakeViewer.setTime(0);"
                                   "window.snakeViewer.play(); return window.snakeViewer.frames()")
    start = time.perf_counter()
    time.sleep(seconds)
    after = driver.execute_script("window.snakeViewer.pause(); return window.snakeViewer.frames()")
    return (after - frames) / (time.perf_counter() - start)


def written_page(ssp, folder: Path, stop: float) -> tuple[Path, Path]:
    """(CSV, page) of the closed loop run for ``stop`` s at h = 0.01 s."""
    from cosim.master import simulate
    from studies.view import write_view
    csv = folder / f"closed_loop_{stop:g}s.csv"
    simulate(ssp, "closed_loop", step_size=0.01, stop_time=stop, output=csv)
    return csv, write_view(csv)[0]


def viewer_figures(ssp, repeats: int = 5) -> dict:
    """The page's sizes [MB] and, where a browser is installed, its first frame [ms] (one
    warm-up, ``repeats`` openings), playback [frames/s] and the 600 s run's first frame."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        csv, page = written_page(ssp, folder, 20.0)
        long_csv, long_page = written_page(ssp, folder, 600.0)
        out = {"csv_mb": csv.stat().st_size / 1e6, "page_mb": page.stat().st_size / 1e6,
               "long_page_mb": long_page.stat().st_size / 1e6, "first_frame_ms": None, "fps": None,
               "long_first_frame_ms": None}
        if not browser_available():
            return out
        driver = headless_chromium(folder / "profile")
        try:
            open_page(driver, page)
            out["first_frame_ms"] = stats([open_page(driver, page) for _ in range(repeats)])
            out["plots"] = len(driver.execute_script("return window.snakeViewer.plots()"))
            out["fps"] = stats([playback_fps(driver) for _ in range(3)])
            out["long_first_frame_ms"] = stats([open_page(driver, long_page)])
        finally:
            driver.quit()
        return out
