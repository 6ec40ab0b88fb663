"""The viewer's page in a real browser: Debian's Chromium, headless, driven by selenium through
Debian's chromedriver (scripts/install_system_deps.sh installs both; no browser download). The
page's test hook ``window.snakeViewer`` says where it drew each head and maps the world to the
canvas; the tests check those against the CSV and the drawing itself by a pixel probe."""
from __future__ import annotations

import io
import time

import numpy as np
import pytest

from cosim.results import read_csv

#: a head's disc is drawn within this many pixels of where the CSV puts it (the issue's bound)
PIXELS = 2.0
#: the head colours of the main and the compared run (viewer.js RUN_COLOURS)
HEAD_COLOURS = ((0xE0, 0x00, 0x00), (0x7A, 0x1F, 0xC0))


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A headless Chromium at a device scale of 1 (a CSS pixel is a screenshot pixel)."""
    from studies.bench.viewer import browser_available, headless_chromium
    if not browser_available():
        pytest.skip("no chromium and chromedriver here (scripts/install_system_deps.sh installs them as root)")
    driver = headless_chromium(tmp_path_factory.mktemp("chromium"))
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def pages(gait_runs, tmp_path_factory):
    """{"contact": page of the contact gait's run, "both": it compared with the paper gait's}."""
    from studies.view import write_view
    folder = tmp_path_factory.mktemp("pages")
    return {"contact": write_view(gait_runs["contact"], out=folder / "contact.html")[0],
            "both": write_view(gait_runs["contact"], gait_runs["paper"], out=folder / "both.html")[0]}


def opened(browser, page):
    """Open ``page`` from file:// and wait until it has drawn its first frame."""
    from studies.bench.viewer import open_page
    open_page(browser, page, timeout=10.0)
    return browser


def hook(browser, expression, *args):
    return browser.execute_script(f"return window.snakeViewer.{expression}", *args)


def csv_head(csv, time_):
    """The head (the front end of link n) at the last sample at or before ``time_``, from the
    CSV: x_n + l_n cos(theta_n), y_n + l_n sin(theta_n)."""
    r = read_csv(csv)
    k = int(np.searchsorted(r["time"], time_ + 1e-12, side="right")) - 1
    n, half = len(r.link_half_lengths), r.link_half_lengths[-1]
    theta = r[f"plant.theta[{n}]"][k]
    return r[f"plant.x[{n}]"][k] + half * np.cos(theta), r[f"plant.y[{n}]"][k] + half * np.sin(theta)


def drawn_at(browser, colour) -> np.ndarray:
    """The centre of the pixels of ``colour`` in a screenshot of the scene's canvas."""
    from PIL import Image
    from selenium.webdriver.common.by import By
    shot = np.asarray(Image.open(io.BytesIO(browser.find_element(By.ID, "scene").screenshot_as_png)).convert("RGB"))
    mask = np.all(np.abs(shot.astype(int) - colour) <= 12, axis=2)
    assert mask.sum() >= 4, f"nothing of the colour {colour} drawn"
    rows, columns = np.nonzero(mask)
    return np.array([columns.mean() + 0.5, rows.mean() + 0.5])


def test_the_page_opens_from_file_with_no_console_error(browser, pages):
    opened(browser, pages["contact"])
    severe = [entry for entry in browser.get_log("browser") if entry["level"] in ("SEVERE", "WARNING")]
    assert severe == [] and hook(browser, "errors") == []
    assert hook(browser, "bodies()") == 1 and len(hook(browser, "plots()")) == 5


def test_scrubbing_to_ten_seconds_draws_the_head_where_the_csv_says(browser, pages, gait_runs):
    opened(browser, pages["contact"])
    hook(browser, "setTime(10)")
    expected = hook(browser, "worldToScreen(arguments[0], arguments[1])", *csv_head(gait_runs["contact"], 10.0))
    assert hook(browser, "headScreen(0)") == pytest.approx(expected, abs=1e-9)
    assert np.hypot(*(drawn_at(browser, HEAD_COLOURS[0]) - expected)) <= PIXELS


def test_play_advances_time_at_the_chosen_speed(browser, pages):
    """At 4x, time runs four times the wall clock: never faster, and at most a few frames slower."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select
    opened(browser, pages["contact"])
    Select(browser.find_element(By.ID, "speed")).select_by_visible_text("4")
    body = browser.find_element(By.TAG_NAME, "body")
    start = time.perf_counter()
    body.send_keys(Keys.SPACE)
    time.sleep(1.0)
    body.send_keys(Keys.SPACE)
    wall = time.perf_counter() - start
    advanced = hook(browser, "time()") - hook(browser, "range()")[0]
    assert 0.75 * 4 * wall <= advanced <= 4 * wall
    frames = hook(browser, "frames()")
    time.sleep(0.2)
    assert hook(browser, "frames()") == frames            # paused: no frame drawn


def test_clicking_a_plot_moves_the_scene_to_its_time(browser, pages, gait_runs):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    opened(browser, pages["contact"])
    canvas = browser.find_elements(By.CSS_SELECTOR, "#plots canvas")[0]
    box, pad = canvas.rect, hook(browser, "plotPad")
    inner = box["width"] - pad["left"] - pad["right"]
    x = pad["left"] + 0.75 * inner
    ActionChains(browser).move_to_element_with_offset(canvas, int(x - box["width"] / 2), 0).click().perform()
    t0, t1 = hook(browser, "range()")
    clicked = hook(browser, "time()")
    assert clicked == pytest.approx(t0 + 0.75 * (t1 - t0), abs=(t1 - t0) / inner)
    expected = hook(browser, "worldToScreen(arguments[0], arguments[1])", *csv_head(gait_runs["contact"], clicked))
    assert hook(browser, "headScreen(0)") == pytest.approx(expected, abs=1e-9)


def test_compare_draws_the_second_run_as_a_second_body(browser, pages, gait_runs):
    opened(browser, pages["both"])
    hook(browser, "setTime(10)")
    assert hook(browser, "bodies()") == 2
    for k, (run, colour) in enumerate(zip(("contact", "paper"), HEAD_COLOURS)):
        expected = hook(browser, "worldToScreen(arguments[0], arguments[1])", *csv_head(gait_runs[run], 10.0))
        assert hook(browser, f"headScreen({k})") == pytest.approx(expected, abs=1e-9)
        assert np.hypot(*(drawn_at(browser, colour) - expected)) <= PIXELS


def test_a_hostile_column_name_cannot_script_the_page(browser, gait_runs, tmp_path):
    from studies.view import write_view
    csv = tmp_path / "hostile.csv"
    lines = gait_runs["contact"].read_text().splitlines()
    lines[0] += ',</script><script>window.pwned=1</script>"q\''
    csv.write_text("\n".join([lines[0]] + [line + ",0" for line in lines[1:]]) + "\n")
    page, _notes = write_view(csv)
    opened(browser, page)
    assert browser.execute_script("return typeof window.pwned") == "undefined"
    assert hook(browser, "errors") == []


@pytest.fixture(scope="module")
def sweep_page(obstacle_ssp, tmp_path_factory):
    """A sweep of three fields (1 s each), one variant's result file removed, and its page."""
    from studies.sweep import run_sweep
    from studies.view import write_view
    folder = tmp_path_factory.mktemp("sweep")
    rows = run_sweep(obstacle_ssp, [{"plant.field_seed": s, "stop_time": 1.0} for s in (11, 12, 13)], folder,
                     base_set="obstacle_aided", workers=1, progress=False)
    (folder / "variants" / f"{rows[2]['id']}.csv").unlink()
    return write_view(folder)[0], rows


def test_the_sweep_page_opens_a_variant_and_says_where_there_is_none(browser, sweep_page):
    from selenium.webdriver.common.by import By
    page, rows = sweep_page
    browser.get(page.resolve().as_uri())
    assert browser.execute_script("return document.body.dataset.ready") == "1"
    assert browser.execute_script("return window.sweepViewer.errors") == []
    browser.find_element(By.CSS_SELECTOR, f'tr[data-id="{rows[2]["id"]}"]').click()
    assert "no result file" in browser.find_element(By.ID, "message").text
    assert browser.current_url == page.resolve().as_uri()                     # stayed
    browser.find_element(By.CSS_SELECTOR, f'tr[data-id="{rows[0]["id"]}"]').click()
    for _ in range(200):
        if browser.execute_script("return document.body.dataset.ready === '1' && !!window.snakeViewer"):
            break
        time.sleep(0.05)
    assert browser.current_url.endswith(f"/variants/{rows[0]['id']}.html")
    assert hook(browser, "pegs(0)") > 0 and hook(browser, "errors") == []      # drawn among its field


def test_the_sweep_table_sorts_by_a_clicked_column(browser, sweep_page):
    from selenium.webdriver.common.by import By
    page, rows = sweep_page
    browser.get(page.resolve().as_uri())
    def mean_v_heading():            # the table is drawn anew at each sort
        return next(th for th in browser.find_elements(By.CSS_SELECTOR, "#head th") if th.text.startswith("mean_v"))
    mean_v_heading().click()
    ascending = [r["id"] for r in sorted(rows, key=lambda r: r["mean_v"])]
    assert browser.execute_script("return window.sweepViewer.order()") == ascending
    mean_v_heading().click()
    assert browser.execute_script("return window.sweepViewer.order()") == ascending[::-1]


def test_a_column_added_from_the_list_gets_a_plot_with_its_unit(browser, pages):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    opened(browser, pages["contact"])
    before = len(hook(browser, "plots()"))
    field = browser.find_element(By.ID, "add")
    field.send_keys("plant.theta_dot[2]")
    field.send_keys(Keys.ENTER)
    browser.execute_script("arguments[0].dispatchEvent(new Event('change'))", field)
    assert len(hook(browser, "plots()")) == before + 1
    assert hook(browser, "plotTitles()")[-1] == "plant.theta_dot[2] [rad/s]"


def test_the_frame_is_saved_as_a_png_of_the_scene(browser, pages):
    from selenium.webdriver.common.by import By
    opened(browser, pages["contact"])
    browser.execute_script("window.__saved = []; HTMLAnchorElement.prototype.click = function () {"
                           " window.__saved.push([this.download, this.href]); };")
    browser.find_element(By.ID, "png").click()
    (name, href), = browser.execute_script("return window.__saved")
    assert name.endswith(".png") and href.startswith("data:image/png;base64,")
    import base64
    assert base64.b64decode(href.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
