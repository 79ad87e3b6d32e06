"""Sphinx configuration of the course site; build it with `python tools/build_site.py` (site/README.md).

The source folder is the repository root, so that the lessons run where they always run (cwd notebooks/
or exercises/, `..` the clone) and their relative links to docs/ pages resolve; `include_patterns` picks
the pages: the landing pages in site/, the student lessons and exercises (never solutions/), docs/ and
results/README.md. Every notebook is executed at build time (MyST-NB) in the budget that
tools/build_site.py sets (smoke unless told otherwise). Cell errors are kept in the pages (an untouched
exercise's checks fail by design); tools/build_site.py then fails the build on any other error.
"""

import os

project = "lsrl_lab: a course on low-switching-cost RL"
author = "lsrl_lab"
root_doc = "site/index"
extensions = ["myst_nb"]
include_patterns = ["site/*.md", "site/_generated/*.md", "notebooks/*.ipynb", "exercises/*.ipynb", "docs/*.md",
                    "results/README.md"]
# docs/instructors.md is for instructors: `lsrl-lab exercises release` leaves it out of the student tree too
exclude_patterns = ["build", "solutions", "docs/instructors.md", "docs/answers.md", ".venv", ".ci-venv",
                    "**/.ipynb_checkpoints"]

myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 4
# A lesson's links to library source (../lsrl_lab/widgets.py) become downloads of that file; links to
# run folders that exist only after a training (../runs/...) resolve to nothing and are plain text.
suppress_warnings = ["myst.xref_missing", "myst.header"]

# tools/build_site.py executes the notebooks first, one per core, into a jupyter-cache, and sets "cache":
# MyST-NB then takes the outputs from there. A bare sphinx-build executes each notebook itself ("force").
nb_execution_mode = os.environ.get("LSRL_SITE_EXECUTE", "force")
nb_execution_cache_path = os.environ.get("LSRL_SITE_CACHE", "")
nb_execution_timeout = int(os.environ.get("LSRL_SITE_TIMEOUT", "900"))   # per notebook, seconds
nb_execution_allow_errors = True        # judged by tools/build_site.py's check_outputs
nb_execution_show_tb = True
nb_merge_streams = True

html_theme = "sphinx_book_theme"
html_title = "lsrl_lab course"
html_theme_options = {"show_toc_level": 2, "use_download_button": True}
html_static_path = []


# --- the shipped results page: every figure and table of results/<domain>/report/, generated ---------
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLES = {"table1": "Table 1's row: RSI and the switching cost against None", "per_task": "reward and cost per task",
          "sigma_sweep": "RSI over σ (the σ sweep)", "ttest": "t-test p-values between criteria",
          "fluctuation": "how much the reward moves between evaluations"}


def results_page() -> str:
    """The Markdown of site/_generated/results.md, from whatever results/*/report/ holds now."""
    lines = ["# The shipped results", "",
             "The reports that `lsrl-lab report results/<domain>` writes from the run folders this repository "
             "ships (`results/<domain>/report/`); [results/README](../../results/README.md) gives each set's "
             "budget, machine and dates, and puts the paper's findings next to them.", ""]
    for domain in sorted(os.listdir(os.path.join(ROOT, "results"))):
        report = os.path.join(ROOT, "results", domain, "report")
        if not os.path.isdir(report):
            continue
        files = sorted(os.listdir(report))
        lines += [f"## {domain}", ""]
        for name in (f for f in files if f.endswith(".png")):
            lines += [f"```{{figure}} ../../results/{domain}/report/{name}", f":alt: {name}", "",
                      f"`results/{domain}/report/{name}`", "```", ""]
        for name in (f for f in files if f.endswith(".md")):
            key = name[len(domain) + 1:-3] if name.startswith(domain + "_") else name[:-3]
            lines += [f"### {TABLES.get(key, key.replace('_', ' '))}", "", f"`results/{domain}/report/{name}`", "",
                      f"```{{include}} ../../results/{domain}/report/{name}", "```", ""]
    return "\n".join(lines)


_generated = os.path.join(ROOT, "site", "_generated", "results.md")
os.makedirs(os.path.dirname(_generated), exist_ok=True)
if not os.path.exists(_generated) or open(_generated).read() != results_page():
    with open(_generated, "w") as f:
        f.write(results_page())
