"""The course site (tools/build_site.py, site/conf.py): built once at the smoke budget into a scratch folder,
then read: a page per lesson, exercise and docs page, each lesson with the figures its run drew, the
shipped results' figures and tables, a landing page with the syllabus, no solutions; and one page
looked at in headless Chromium (a screenshot in $LSRL_BROWSER_ARTIFACTS, else the test's tmp folder).

Needs the site extra (in dev) and Debian's chromium and chromium-driver (.ci/run installs them).
"""

import json
import os
import re
import sys
import time
from pathlib import Path

import pytest

from conftest import require_chromium

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import build_site  # noqa: E402

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("site")

LESSONS = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
EXERCISES = sorted(p.stem for p in (ROOT / "exercises").glob("*.ipynb"))
# instructors.md and answers.md are not for students
DOCS = sorted(p.stem for p in (ROOT / "docs").glob("*.md") if p.stem not in ("instructors", "answers"))
REPORTS = sorted((ROOT / "results").glob("*/report"))
IMG = re.compile(r'<img[^>]*\ssrc="([^"]+)"')


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site") / "html"
    seconds, per_notebook = build_site.build(out, "smoke")
    print(f"\nbuilt the site in {seconds:.0f} s into {out}; each notebook's execution (s): "
          + ", ".join(f"{name} {took:.0f}" for name, took in sorted(per_notebook.items(), key=lambda i: -i[1])))
    return out


def _page(site: Path, doc: str) -> str:
    page = site / f"{doc}.html"
    assert page.is_file(), f"the site has no page {doc}.html"
    return page.read_text()


def _images(site: Path, doc: str) -> list[str]:
    """The page's images (srcs relative to the site); each must be a file of the site."""
    srcs = [os.path.normpath(os.path.join(os.path.dirname(doc), s)) for s in IMG.findall(_page(site, doc))
            if not s.startswith(("http", "data:"))]
    missing = [s for s in srcs if not (site / s).is_file()]
    assert not missing, f"{doc}.html shows images that are not in the site: {missing}"
    return srcs


def _png_outputs(site: Path, doc: str) -> int:
    nb = json.loads((site.parent / "jupyter_execute" / f"{doc}.ipynb").read_text())
    return sum("image/png" in o.get("data", {}) for c in nb["cells"] for o in c.get("outputs", []))


@pytest.mark.parametrize("lesson", LESSONS)
def test_each_lesson_is_a_page_with_its_figures(site, lesson):
    doc = f"notebooks/{lesson}"
    drawn = _png_outputs(site, doc)
    assert drawn >= 1, f"{lesson} drew no figure when the site was built"
    generated = [s for s in _images(site, doc) if s.startswith("_images/")]
    assert len(generated) >= drawn, f"{lesson}: its run drew {drawn} figures, its page shows {len(generated)}"


def test_every_exercise_and_docs_page_is_a_page_and_no_solution_is(site):
    for name in EXERCISES:
        page = _page(site, f"exercises/{name}")
        assert "NotImplementedError" in page, f"exercises/{name}.html is not the student's version"
    for name in DOCS:
        _page(site, f"docs/{name}")
    solutions = {p.read_bytes() for p in (ROOT / "solutions").iterdir() if p.is_file()}
    leaked = sorted(p.relative_to(site).as_posix() for p in site.rglob("*") if p.is_file() and p.suffix in
                    (".py", ".ipynb") and p.read_bytes() in solutions)
    assert not (site / "solutions").exists() and not leaked, f"solutions reached the site: {leaked}"
    for name in ("instructors", "answers"):
        assert not (site / "docs" / f"{name}.html").exists(), f"docs/{name}.md is for instructors, not the site"


def test_the_shipped_results_page_holds_every_report_figure_and_table(site):
    page, shown = _page(site, "site/_generated/results"), _images(site, "site/_generated/results")
    for report in REPORTS:
        for png in sorted(report.glob("*.png")):
            assert any(Path(s).name == png.name for s in shown), f"the results page lacks {png.relative_to(ROOT)}"
        for table in sorted(report.glob("*.md")):
            header = table.read_text().splitlines()[0].split("|")[1].strip()
            assert f"results/{report.parent.name}/report/{table.name}" in page and f">{header}<" in page, \
                f"the results page lacks the table {table.relative_to(ROOT)}"
    tables = [t for r in REPORTS for t in sorted(r.glob("*.md"))]
    # A '|' inside a cell (unescaped) gives the header more cells than the separator: no table, just text.
    suspect = [t.relative_to(ROOT).as_posix() for t in tables
               if len(set(line.count("|") for line in t.read_text().splitlines()[:2])) > 1]
    assert page.count("<table") >= len(tables), (
        f"{len(tables) - page.count('<table')} of the {len(tables)} report tables render as text, not as "
        f"tables; header and separator rows differ in {suspect}")


def test_the_landing_page_has_the_syllabus_and_links_every_lesson(site):
    page = _page(site, "site/index")
    assert "Syllabus" in page and "Run a lesson" in page
    for lesson in LESSONS:
        assert f"../notebooks/{lesson}.html" in page, f"the landing page does not link {lesson}"
    assert 'url=site/index.html' in (site / "index.html").read_text()


def test_a_lesson_figure_renders_in_chromium(site, tmp_path):
    """Headless Chromium opens lesson 02's page: its figures load (a decoded image, not a broken one)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, driver_path = require_chromium()
    artifacts = Path(os.environ.get("LSRL_BROWSER_ARTIFACTS") or tmp_path)
    artifacts.mkdir(parents=True, exist_ok=True)
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1300,1000"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        driver.get((site / "notebooks" / "02_gymic.html").as_uri())
        figures = driver.find_elements("css selector", ".cell_output img")
        assert figures, "lesson 02's page shows no output figure"
        figure = figures[0]
        driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", figure)
        deadline = time.monotonic() + 20
        while not driver.execute_script("return arguments[0].complete && arguments[0].naturalWidth", figure):
            assert time.monotonic() < deadline, "lesson 02's first figure never loaded"
            time.sleep(0.2)
        width = driver.execute_script("return arguments[0].naturalWidth", figure)
        shot = artifacts / "site_02_gymic_figure.png"
        figure.screenshot(str(shot))
        driver.save_screenshot(str(artifacts / "site_02_gymic_page.png"))
    finally:
        driver.quit()
    import matplotlib.image as mpimg
    pixels = mpimg.imread(shot)
    assert width > 100 and pixels.std() > 0.05, f"the figure's screenshot {shot} is blank (width {width})"


def test_the_site_tells_the_truth_about_binder():
    """site/run.md and the landing page say this repository has no Binder file; once one is committed,
    they must change."""
    files = [n for n in ("requirements.txt", "environment.yml", "binder", ".binder") if (ROOT / n).exists()]
    claims = {"site/run.md": "This repository has no Binder environment file",
              "site/index.md": "**Binder** does not work yet"}
    for page, claim in claims.items():
        says_none = claim in (ROOT / page).read_text()
        assert says_none == (not files), \
            f"{page}'s Binder text is out of date: the root has {files or 'no Binder file'}"


# --- the build's check of executed notebooks, on hand-made ones ------------------------------------
def _executed(folder: Path, name: str, *errors, ran: bool = True):
    folder.mkdir(parents=True, exist_ok=True)
    outputs = ([{"output_type": "stream", "name": "stdout", "text": "ran\n"}] if ran else []) + [
        {"output_type": "error", "ename": e, "evalue": v, "traceback": []} for e, v in errors]
    (folder / f"{name}.ipynb").write_text(json.dumps({"cells": [{"cell_type": "code", "outputs": outputs}]}))


def test_check_outputs_allows_only_an_exercises_own_checks(tmp_path):
    _executed(tmp_path / "notebooks", "01_ok")
    _executed(tmp_path / "exercises", "ex01", ("AssertionError", "ex01 check: not implemented yet"),
              ("NotImplementedError", "Exercise: one line"))
    assert build_site.check_outputs(tmp_path) == []
    _executed(tmp_path / "exercises", "ex02", ("ValueError", "shapes do not match"))
    _executed(tmp_path / "notebooks", "02_bad", ("AssertionError", "not implemented yet"))
    problems = build_site.check_outputs(tmp_path)
    assert len(problems) == 2 and "02_bad" in problems[0] and "ValueError" in problems[1]
    _executed(tmp_path / "notebooks", "03_never", ran=False)   # what MyST-NB's cache mode wrote: no outputs
    assert build_site.check_outputs(tmp_path)[1] == "notebooks/03_never.ipynb has no outputs: it was not executed"
    assert build_site.check_outputs(tmp_path / "none") == [f"no executed notebooks in {tmp_path / 'none'}"]
