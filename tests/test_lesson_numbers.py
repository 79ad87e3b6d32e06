"""The numbers the lessons' prose repeats agree with the code, the shipped results and each other.

Each lesson states a budget, a cost or a timing in words; the library's presets and the shipped run
folders hold the same numbers. This test reads the lesson sources (`notebooks/0N_*.py`) and
`docs/protocol.md` and fails when either side changes without the other (issue 26, item 5).
"""

from __future__ import annotations

import ast
import json
import math
import re
from pathlib import Path

import pytest

from lsrl_lab.config import make_config

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
PROTOCOL = ROOT / "docs" / "protocol.md"
RESULTS = ROOT / "results"
CONVENTION_LINK = "protocol.md#the-cost-convention"


def lesson(number: str) -> str:
    (path,) = NOTEBOOKS.glob(f"{number}_*.py")
    return path.read_text(encoding="utf-8")


def prose(text: str) -> str:
    """Comment text with the '# ' prefixes removed and lines joined, so a phrase may wrap."""
    lines = [line[2:] if line.startswith("# ") else line.lstrip("#") for line in text.splitlines()]
    return re.sub(r"\s+", " ", " ".join(lines))


def number(text: str) -> float:
    """'29 800', '18,000', '1.5M', '100K' -> float."""
    text = text.replace(",", "").replace(" ", "").replace("\u2009", "")
    scale = {"K": 1e3, "M": 1e6}.get(text[-1:], 1.0)
    return float(text.rstrip("KM")) * scale


def summary(run: Path) -> dict:
    return json.loads((run / "summary.json").read_text())


# --- budgets --------------------------------------------------------------------------------------

def test_mujoco_paper_budget_in_prose_is_the_preset():
    k = make_config("mujoco:Hopper", "none", "paper").total_steps
    found = []
    for n in ("01", "02", "03", "04", "05", "06"):
        text = prose(lesson(n))
        found += [(n, m) for m in re.findall(r"(\d+(?:\.\d+)?M) env steps", text)]
        found += [(n, m) for m in re.findall(r"(\d+(?:\.\d+)?M) MuJoCo", text)]
    assert found, "no lesson states MuJoCo's paper budget"
    wrong = [(n, m) for n, m in found if number(m) != k]
    assert not wrong, f"MuJoCo's paper preset runs {k:,} env steps; lessons say {wrong}"
    assert re.search(r"1\.5M env steps", prose(PROTOCOL.read_text())) and k == 1_500_000


def test_atari_paper_budget_in_prose_is_the_preset():
    k = make_config("atari:Pong", "none", "paper").total_steps
    found = [(n, m) for n in ("01", "02", "03", "04", "05", "06")
             for m in re.findall(r"(\d+(?:\.\d+)?M) agent steps", prose(lesson(n)))]
    assert found
    assert all(number(m) == k for _, m in found), found


def test_gymic_presets_in_lesson_02():
    text = prose(lesson("02"))
    quick = re.search(r"preset `quick` \((\d+K) env steps per run\)", text)
    assert quick and number(quick.group(1)) == make_config("gymic", "none", "quick").total_steps


# --- the cost convention --------------------------------------------------------------------------

def test_one_account_of_the_cost_convention():
    doc = PROTOCOL.read_text(encoding="utf-8")
    assert doc.count("### The cost convention") == 1
    # every lesson that discusses Ĉ or Eq. 1's counting links the one account
    for n in ("01", "04", "06"):
        assert CONVENTION_LINK in lesson(n), f"lesson {n} does not link {CONVENTION_LINK}"
    # the sentence issue 26 found in lesson 01 (None "once per env step" on MuJoCo) is gone
    for n in ("01", "02", "03", "04", "05", "06"):
        assert "None switches once per env step" not in prose(lesson(n)), n


def none_cost(env: str) -> float:
    c = make_config(env, "none", "paper")
    per = getattr(c.agent, "replay_period", None) or c.agent.update_every
    return (c.total_steps - c.agent.learning_starts) / per


def test_none_and_fix_costs_quoted_match_the_presets():
    doc = prose(PROTOCOL.read_text(encoding="utf-8"))
    gymic, atari, mujoco = none_cost("gymic"), none_cost("atari:Pong"), none_cost("mujoco:Hopper")
    assert (gymic, atari, mujoco) == (20_000, 745_000, 29_800)
    for value in (gymic, atari, mujoco):
        assert f"{value:,.0f}" in doc
    fix = {e: (make_config(e, "fix", "paper").total_steps - make_config(e, "fix", "paper").agent.learning_starts)
           / make_config(e, "fix", "paper").criterion_params.get("n", 1000) for e in ("gymic", "mujoco:Hopper")}
    assert f"FIX_1000 costs {fix['gymic']:,.0f} in a GYMIC paper run and {fix['mujoco:Hopper']:,.0f}" in doc
    # the two shifts between the conventions
    assert f"ln 4 = {math.log(4):.2f}" in doc and f"ln 50 = {math.log(50):.2f}" in doc
    assert make_config("mujoco:Hopper", "none", "paper").agent.update_every == 50
    assert make_config("gymic", "none", "paper").agent.replay_period == 4
    l04 = prose(lesson("04"))
    assert "(1.5M − 10K)/50 = 29 800 switches" in l04
    assert f"FIX_1000 costs {fix['mujoco:Hopper']:,.0f}".replace(",", " ") in l04
    assert "(3M − 20K) / 4 = 745 000" in prose(lesson("03"))


# --- timings --------------------------------------------------------------------------------------

def hours(text: str, pattern: str) -> list[float]:
    return [float(x) for x in re.findall(pattern, text)]


def test_lesson_03_per_run_hours_and_totals_agree():
    raw, text = lesson("03"), prose(lesson("03"))
    bench = re.search(r"env (\d+\.\d+) ms \+ acting (\d+\.\d+) ms per agent step, (\d+\.\d+) ms per update", text)
    assert bench, "lesson 03 no longer quotes bench_atari.py's per-step costs"
    env_ms, act_ms, update_ms = map(float, bench.groups())
    c = make_config("atari:Pong", "none", "paper")
    bound_h = (c.total_steps * (env_ms + act_ms)
               + (c.total_steps - c.agent.learning_starts) / c.agent.replay_period * update_ms) / 3.6e6
    per_run = (hours(text, r"≈ (\d+\.\d) h of one core per run")
               + hours(raw, r"~(\d+\.\d) h of one core each")
               + hours(text, r"not its ~(\d+(?:\.\d)?) h"))
    assert len(per_run) >= 3 and len(set(per_run)) == 1, f"lesson 03's per-run hour figures differ: {per_run}"
    # the quoted milliseconds are rounded and the figure includes a few evaluations: 2%
    assert per_run[0] == pytest.approx(bound_h, rel=0.02), (per_run, bound_h)
    policy_h = hours(text, r"≈ (\d+\.\d) h under Policy")[0]
    per_game = hours(text, r"≈ (\d+) core-hours per game and seed")[0]
    assert per_game == pytest.approx(5 * per_run[0] + policy_h, abs=0.6)
    runs = 56 * 6 * 3
    assert f"for the {runs} runs" in text
    totals = [number(x) for x in re.findall(r"≈ (\d+ \d{3}) core-hours", text)]
    assert totals and all(t == pytest.approx(per_game * runs / 6, rel=0.02) for t in totals), totals
    # the paper budget's wall time, told in the header and in the parameters cell
    header = re.search(r"about (\d+)–(\d+) hours\*\* on a 2-core CPU", text)
    cell = re.search(r"about (\d+)-(\d+) h on a 2-core CPU: 3M agent steps per run", raw)
    assert header and cell and header.groups() == cell.groups()
    lo = int(header.group(1))
    assert lo <= 2 * per_run[0] + 1 and math.floor(2 * per_run[0]) <= int(header.group(2))


def test_lesson_04_per_run_hours_and_totals_agree():
    text = prose(lesson("04"))
    c = make_config("mujoco:Hopper", "none", "paper")
    header = re.search(r"one run costs (\d\.\d)–(\d\.\d) hours of one core", text)
    section5 = re.search(r"\*\*(\d\.\d)–(\d\.\d) h per paper run\*\*", text)
    assert header and section5 and header.groups() == section5.groups(), (header, section5)
    lo, hi = map(float, header.groups())
    slices = [tuple(map(float, m))
              for m in re.findall(r"(\d\.\d)–(\d\.\d) ms (?:per env step )?on (?:Hopper|Swimmer)", text)]
    assert slices
    learning = c.total_steps - c.agent.learning_starts
    assert min(s[0] for s in slices) * learning / 3.6e6 == pytest.approx(lo, abs=0.1)
    assert max(s[1] for s in slices) * learning / 3.6e6 == pytest.approx(hi, abs=0.1)
    core = re.search(r"about (\d+)–(\d+) core-hours", text)
    assert core and float(core.group(1)) == pytest.approx(108 * lo, rel=0.05) \
        and float(core.group(2)) == pytest.approx(108 * hi, rel=0.05)
    days = [tuple(map(int, m)) for m in re.findall(r"(\d)–(\d) days", text)]
    assert days and set(days) == {(round(108 * lo / 48), round(108 * hi / 48))}, days


def test_lesson_02_paper_budget_time_told_once():
    text = prose(lesson("02"))
    minutes = set(re.findall(r"about (\d+) minutes", text)) | set(re.findall(r"about (\d+) min on a", lesson("02")))
    assert minutes == {"25"}, minutes
    assert "an hour" not in text
    # lesson 06 retrains the same 18 paper runs and quotes the same time
    l06 = prose(lesson("06"))
    assert set(re.findall(r"about (\d+) minutes on a 2-core CPU", l06)) == minutes
    assert set(re.findall(r"about (\d+) min on a 2-core CPU", lesson("06"))) == minutes


def test_lesson_03_shipped_wall_times_are_computed_not_quoted():
    text = prose(lesson("03"))
    assert "summary.json" in text and "r.wall_time" in lesson("03")
    assert "about an hour on one core" not in text
    walls = [summary(p)["wall_time_s"] for p in (RESULTS / "atari").glob("atari-*") if (p / "summary.json").exists()]
    assert walls


# --- numbers quoted beside the interpretations ------------------------------------------------------

def report_row(domain: str, criterion: str) -> list[str]:
    table = (RESULTS / domain / "report" / f"{domain}_table1.md").read_text(encoding="utf-8")
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells and cells[0] == criterion:
            return cells
    raise AssertionError(f"{criterion} not in {domain}_table1.md")


def test_lesson_02_policy_gap_quotes_the_shipped_report_and_the_paper():
    text = prose(lesson("02"))
    ours = report_row("gymic", "policy")[2]                 # RSI (C^=K)
    assert f"Policy {ours} against the paper's 4.16" in text
    paper = (ROOT.parent / "shared" / "paper")
    if paper.is_dir():
        tex = " ".join(p.read_text(errors="ignore") for p in paper.glob("*.tex"))
        assert "4.16" in tex
    costs = [summary(p)["switching_cost"] for p in (RESULTS / "gymic").glob("gymic-policy-paper-seed*")]
    assert f"{sum(costs) / len(costs):.1f} switches per run" in text
    assert "not comparable" in text and "σ_p = 0.25" in text


def test_lesson_06_atari_interpretation_quotes_the_shipped_runs():
    text = prose(lesson("06"))
    pong = {}
    for p in (RESULTS / "atari").glob("atari-Pong-*"):
        form = json.loads((p / "config.json").read_text())["config"].get("criterion_params", {}).get("form")
        pong[summary(p)["criterion"] + ("-text" if form == "text" else "")] = summary(p)
    assert pong["info-text"]["switching_cost"] == 0
    assert f"{pong['info']['switching_cost']} times on Pong" in text
    assert f"Feature deployed {pong['feature']['switching_cost']} time" in text
    assert f"{pong['none']['switching_cost']:,}" in text
    assert all(s["final_reward"] == -21.0 for s in pong.values()) and "R = −21" in text


def test_lesson_04_kl_sentence_reads_the_printed_fraction():
    raw, text = lesson("04"), prose(lesson("04"))
    assert "hundredths of a nat" not in text            # the smoke run prints delta = 0.14 nats
    assert "policy_crit.statistic(states) / policy_crit.sigma_p" in raw
    assert "about a tenth of σ_p = 1.5 (the printed fraction" in text


@pytest.mark.parametrize("n", ["01", "02", "03", "04", "05", "06"])
def test_each_lesson_ends_with_an_answered_self_check(n):
    raw = lesson(n)
    tail = raw[raw.rindex("# %%"):]
    assert "# ## Self-check" in tail, f"lesson {n}'s last cell is not its self-check quiz"
    questions = re.findall(r"^# \*\*Q\d+\.\*\*", tail, re.M)
    answers = re.findall(r"^# <details><summary>Answer</summary>$", tail, re.M)
    assert 3 <= len(questions) <= 5 and len(answers) == len(questions) == tail.count("# </details>")


def test_smoke_and_quick_costs_quoted_match_the_presets():
    run_steps = ast.literal_eval(re.search(r"RUN_STEPS = (\{[^}]*\})", lesson("03")).group(1))   # its smoke budget
    smoke = make_config("atari:Pong", "none", "smoke", **run_steps)
    assert (f"smoke: ({smoke.total_steps} − {smoke.agent.learning_starts}) / {smoke.agent.replay_period} = "
            f"{(smoke.total_steps - smoke.agent.learning_starts) // smoke.agent.replay_period}") in prose(lesson("03"))
    quick = make_config("mujoco:Hopper", "none", "quick")
    bursts = (quick.total_steps - quick.agent.learning_starts) // quick.agent.update_every
    assert f"the costs are those of {bursts:,} bursts of {quick.agent.gradient_steps} updates" in prose(lesson("04"))
    costs = {summary(p)["switching_cost"] for p in (RESULTS / "mujoco").glob("mujoco-*-none-quick-seed*")}
    assert costs == {bursts}


def test_lesson_04_policy_stall_quotes_the_shipped_runs():
    text = prose(lesson("04"))
    runs = sorted((RESULTS / "mujoco").glob("mujoco-HalfCheetah-policy-quick-seed*"))
    assert len(runs) == 3, runs
    costs = [summary(p)["switching_cost"] for p in runs]
    last = [max(int(line.split(",")[0]) for line in (p / "switches.csv").read_text().splitlines()[1:]) for p in runs]
    before = math.ceil(max(last) / 100) / 10                  # e.g. 29,184 -> "29.2K"
    assert f"Policy deploys {min(costs)}–{max(costs)} times, all before {before}K env steps" in text
    left = summary(runs[0])["total_steps"] / 1000 - before   # K env steps after the last switch, at least
    assert f"the remaining {int(left) // 10 * 10}K env steps or more" in text
    rewards = [f"{r:,.0f}".replace("-", "−") for r in sorted(summary(p)["final_reward"] for p in runs)]
    assert f"R {rewards[0]}, {rewards[1]} and {rewards[2]} for the three seeds" in text
    assert f"Policy deploys {min(costs)}–{max(costs)} times on HalfCheetah and then stops" in text   # the self-check
