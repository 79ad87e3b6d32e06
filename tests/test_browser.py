"""A lesson as a student meets it: JupyterLab in headless Chromium runs notebooks/02_gymic (the lesson of the
threshold explorer) at the smoke budget, and the test looks at what the page shows.

JupyterLab runs on 127.0.0.1, a free port, with a token, on a copy of notebooks/ in a scratch folder,
with its own settings and workspace folders; it is stopped at the end. The kernel gets LSRL_BUDGET=smoke,
the smoke budget, without LSRL_SMOKE=1 or pytest's variables, which make the explorer draw its static
figure (lsrl_lab.widgets.interactive_available): here the slider is what is tested. Screenshots (the
lesson's top, the explorer before and after the slider moves) go to $LSRL_BROWSER_ARTIFACTS, else to the
test's tmp folder; the test prints where.

Needs Debian's chromium and chromium-driver (.ci/run installs them) and the dev extra (jupyterlab,
selenium). Run alone: python -m pytest tests/test_browser.py -s
"""

import importlib.util
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
import uuid
from pathlib import Path

import pytest

from conftest import require_chromium

ROOT = Path(__file__).resolve().parents[1]
LESSON = "02_gymic.ipynb"                 # the lightest lesson that shows the threshold explorer
CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
RUN_ALL_TIMEOUT = 300                     # s; the lesson takes 25-60 s at the smoke budget
# What a student must never see: the widget manager failing, and tqdm without ipywidgets' frontend.
NEVER_SHOWN = ("Error displaying widget", "IProgress not found", "Failed to load model class")
# Appended to the test's copy of the lesson: it prints the legend of each explorer's latest figure, the
# same text the figure shows ("0.97: 7 switches (= recorded)"), so that the page can be read as text.
LEGENDS_CELL = """# added by tests/test_browser.py to its copy of the lesson
from lsrl_lab.widgets import ThresholdExplorer
for x in [v for v in Out.values() if isinstance(v, ThresholdExplorer)]:
    print("explorer", x.mode, "|", " | ".join(t.get_text() for t in x.figure.axes[0].get_legend().get_texts()[1:]))"""


# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("browser")


def _require_browser():
    """The test needs a browser: without one it fails under CI (never skips there) and is skipped elsewhere
    with the line that installs it (conftest.require_chromium)."""
    require_chromium()
    missing = [module for module in ("selenium", "jupyterlab") if importlib.util.find_spec(module) is None]
    if missing:
        pytest.fail(f"{' and '.join(missing)} missing: pip install -e \".[dev]\"", pytrace=False)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _api(base: str, token: str, path: str):
    request = urllib.request.Request(f"{base}{path}", headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(request, timeout=10) as response:
        return json.loads(response.read())


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    folder = Path(os.environ.get("LSRL_BROWSER_ARTIFACTS") or tmp_path_factory.mktemp("browser"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"\nbrowser screenshots in {folder}")
    return folder


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """(base URL, token, root folder) of a JupyterLab serving a copy of notebooks/; stopped afterwards."""
    _require_browser()
    tmp = tmp_path_factory.mktemp("lab")
    root = tmp / "course"
    shutil.copytree(ROOT / "notebooks", root / "notebooks", ignore=shutil.ignore_patterns("*.py", ".ipynb_checkpoints"))
    lesson = root / "notebooks" / LESSON
    nb = json.loads(lesson.read_text())
    nb["cells"].append({"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [],
                        "source": LEGENDS_CELL})
    lesson.write_text(json.dumps(nb))
    # All cells in the page (no windowing, so every output can be read), no news prompt.
    settings = tmp / "settings"
    (settings / "@jupyterlab" / "notebook-extension").mkdir(parents=True)
    (settings / "@jupyterlab" / "notebook-extension" / "tracker.jupyterlab-settings").write_text(
        json.dumps({"windowingMode": "none"}))
    (settings / "@jupyterlab" / "docmanager-extension").mkdir(parents=True)       # the test saves, once
    (settings / "@jupyterlab" / "docmanager-extension" / "plugin.jupyterlab-settings").write_text(
        json.dumps({"autosave": False}))
    (settings / "@jupyterlab" / "apputils-extension").mkdir(parents=True)
    (settings / "@jupyterlab" / "apputils-extension" / "notification.jupyterlab-settings").write_text(
        json.dumps({"fetchNews": "false", "checkForUpdates": False}))
    port, token = _free_port(), uuid.uuid4().hex
    env = {k: v for k, v in os.environ.items()
           if k not in ("LSRL_SMOKE", "MPLBACKEND", "LSRL_STATIC_WIDGETS") and not k.startswith("PYTEST_")}
    env.update(LSRL_BUDGET="smoke", JUPYTERLAB_SETTINGS_DIR=str(settings),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp / "workspaces"), JUPYTER_CONFIG_DIR=str(tmp / "config"),
               JUPYTER_RUNTIME_DIR=str(tmp / "runtime"), JUPYTER_DATA_DIR=str(tmp / "data"))
    log = (tmp / "lab.log").open("w")
    proc = subprocess.Popen([sys.executable, "-m", "jupyterlab", "--no-browser", "--ip=127.0.0.1",
                             f"--port={port}", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
                             "--ServerApp.port_retries=0", "--allow-root"],
                            env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                _api(base, token, "/api/status")
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"JupyterLab did not start: {(tmp / 'lab.log').read_text()[-2000:]}", pytrace=False)
                time.sleep(0.5)
        yield base, token, root
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


@pytest.fixture(scope="module")
def browser(lab):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000",
                "--disable-gpu"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()


def _wait(predicate, timeout: float, what: str, poll: float = 0.5):
    """predicate()'s first truthy value within `timeout`; an element the page replaced while it was read
    (a widget redrawing its figure) counts as not yet."""
    from selenium.common.exceptions import StaleElementReferenceException

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            value = predicate()
        except StaleElementReferenceException:
            value = None
        if value:
            return value
        time.sleep(poll)
    pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}", pytrace=False)


def _prompts(driver) -> list[str]:
    return [p.text.strip() for p in driver.find_elements("css selector", ".jp-CodeCell .jp-InputPrompt")]


def test_lesson_runs_and_the_explorer_is_live(lab, browser, artifacts):
    from selenium.webdriver.common.action_chains import ActionChains

    base, token, root = lab
    driver = browser
    driver.get(f"{base}/lab/tree/notebooks/{LESSON}?token={token}")
    _wait(lambda: _api(base, token, "/api/kernels"), 60, "the lesson's kernel to start")
    _wait(lambda: driver.find_elements("css selector", ".jp-Notebook .jp-CodeCell"), 60, "the notebook to render")
    _wait(lambda: _api(base, token, "/api/kernels")[0]["execution_state"] == "idle", 60, "an idle kernel")
    time.sleep(1)
    driver.save_screenshot(str(artifacts / "lesson_top.png"))

    # Run -> Run All Cells, as a student does.
    driver.find_element("xpath", "//div[contains(@class,'lm-MenuBar-itemLabel') and text()='Run']").click()
    run_all = ("//li[contains(@class,'lm-Menu-item')]"
               "[.//div[contains(@class,'lm-Menu-itemLabel') and text()='Run All Cells']]")
    _wait(lambda: driver.find_elements("xpath", run_all), 10, "the Run menu")[0].click()

    def finished():
        prompts = _prompts(driver)
        busy = any(p in ("[*]:", "[ ]:", "") for p in prompts)
        return not busy and _api(base, token, "/api/kernels")[0]["execution_state"] == "idle"

    start = time.monotonic()
    _wait(lambda: finished() or _stopped(driver, base, token), RUN_ALL_TIMEOUT, "Run All Cells to finish", poll=2)
    print(f"ran all cells of {LESSON} in {time.monotonic() - start:.0f} s")

    # Every cell ran, none has an error output (read from the notebook the page saves).
    nb_path = root / "notebooks" / LESSON
    unsaved = nb_path.stat().st_mtime_ns
    driver.find_element("css selector", ".jp-Notebook").click()
    ActionChains(driver).key_down("\ue009").send_keys("s").key_up("\ue009").perform()        # Ctrl+S
    _wait(lambda: nb_path.stat().st_mtime_ns != unsaved, 30, "the notebook to be saved")
    time.sleep(1)
    cells = [c for c in json.loads(nb_path.read_text())["cells"] if c["cell_type"] == "code"]
    errors = [f"cell {i}: {o['ename']}: {o['evalue']}" for i, c in enumerate(cells) for o in c["outputs"]
              if o["output_type"] == "error"]
    assert not errors, f"{LESSON} shows errors: {errors}"
    unrun = [i for i, c in enumerate(cells) if c.get("execution_count") is None and "".join(c["source"]).strip()]
    assert not unrun, f"{LESSON}: code cells {unrun} did not run"
    page = driver.find_element("css selector", ".jp-Notebook").text
    shown = [s for s in NEVER_SHOWN if s in page]
    assert not shown, f"{LESSON} shows {shown}"

    # The explorer: a live slider with its figure in an Output widget, not the static figure.
    sliders = driver.find_elements("css selector", ".jp-OutputArea .widget-slider")
    assert len(sliders) >= 1, "the threshold explorer shows no slider (the static fallback, or no widget at all)"
    explorer = sliders[0].find_element("xpath", "./ancestor::div[contains(@class,'widget-vbox')][1]")
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", explorer)
    image = _wait(lambda: explorer.find_elements("css selector", ".widget-output img"), 30, "the explorer's figure")[0]
    before = {"src": image.get_attribute("src"), "value": explorer.find_element("css selector", ".widget-readout").text}
    explorer.screenshot(str(artifacts / "explorer_before.png"))

    # Drag the handle a fifth of the way left, as a student drags it.
    handle = explorer.find_element("css selector", ".noUi-handle")
    track = explorer.find_element("css selector", ".noUi-target")
    ActionChains(driver).click_and_hold(handle).move_by_offset(-track.size["width"] // 5, 0).release().perform()

    def redrawn():
        imgs = explorer.find_elements("css selector", ".widget-output img")
        return imgs and imgs[0].get_attribute("src") != before["src"] and imgs[0]
    image = _wait(redrawn, 30, "the explorer to redraw after the slider moved")
    after_value = explorer.find_element("css selector", ".widget-readout").text
    time.sleep(0.5)
    explorer.screenshot(str(artifacts / "explorer_after.png"))
    assert float(after_value) < float(before["value"]), f"the slider's readout went {before['value']} -> {after_value}"

    # The figure's legend, as text: before, the run's own threshold; after, a line for the new one with
    # another switch count. Shift+Enter on the appended cell prints it again.
    last = driver.find_elements("css selector", ".jp-CodeCell")[-1]       # the appended cell
    own = _legend(last)
    assert own[0] == "interactive" and len(own[1]) == 1, f"before the slider moved, the explorer says {own}"
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", last)
    last.find_element("css selector", ".jp-InputPrompt").click()
    ActionChains(driver).key_down("\ue008").send_keys("\ue007").key_up("\ue008").perform()    # Shift+Enter
    moved = _wait(lambda: len(_legend(last)[1]) == 2 and _legend(last), 30, "the legend of the moved slider")
    (own_thr, own_count), (new_thr, new_count) = moved[1]
    assert (own_thr, own_count) == own[1][0]
    assert abs(new_thr - float(after_value)) < 1e-4, \
        f"the figure drew threshold {new_thr}, the slider says {after_value}"
    assert new_count != own_count, f"moving the slider from {own_thr} to {new_thr} left the switch count at {own_count}"
    print(f"explorer: sigma_f {own_thr} -> {new_thr}, replayed switches {own_count} -> {new_count}")
    page = driver.find_element("css selector", ".jp-Notebook").text
    assert not [s for s in NEVER_SHOWN if s in page], f"after the slider moved, {LESSON} shows an error"


def _legend(cell) -> tuple[str, list[tuple[float, int]]]:
    """The first explorer's mode and (threshold, replayed switches) per legend line, from the appended cell."""
    text = cell.find_element("css selector", ".jp-OutputArea").text
    line = next((row for row in text.splitlines() if row.startswith("explorer ")), "explorer none |")
    mode, _, labels = line[len("explorer "):].partition(" | ")
    pairs = [re.match(r"([-+.\de]+): (\d+) switch", label.strip()) for label in labels.split(" | ") if label.strip()]
    return mode.strip(), [(float(m.group(1)), int(m.group(2))) for m in pairs if m]


def _stopped(driver, base, token, held=[0]) -> bool:
    """Run All stops at a cell that raises: the kernel idle, nothing running, cells left unrun, for 3 polls
    in a row (between two cells the kernel is idle for a moment)."""
    prompts = _prompts(driver)
    idle = _api(base, token, "/api/kernels")[0]["execution_state"] == "idle"
    ran = any(p not in ("[ ]:", "") for p in prompts)
    held[0] = held[0] + 1 if idle and ran and "[*]:" not in prompts and any(p in ("[ ]:", "") for p in prompts) else 0
    return held[0] >= 3
