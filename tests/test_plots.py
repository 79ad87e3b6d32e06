"""Tests of the figures (lsrl_lab.plots): Fig. 3's numbers worked by hand, Figs. 1/2/4/5 drawn from runs."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from lsrl_lab import make_config, plots
from lsrl_lab.diagnostics import UpdateDifferences
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import RunResult

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("plots")


def _run(env, criterion, curve, switches, total=100, seed=0):
    cfg = make_config(env=env, criterion=criterion, preset="smoke", seed=seed, total_steps=total, learning_starts=0)
    return RunResult(config=cfg, switch_steps=np.asarray(switches, dtype=np.int64),
                     switch_forced=np.zeros(len(switches), dtype=bool),
                     switch_statistic=np.full(len(switches), np.nan),
                     eval_curve=np.asarray(curve, dtype=np.float64), episode_returns=np.zeros((0, 2)),
                     trace=np.zeros((0, 2)))


@pytest.fixture(scope="module")
def atari_runs():
    # data table: pong random -17.95, human 15.46; breakout random 1.77, human 27.86
    return [
        _run("atari:Pong", "none", [(0, -17.95), (100, 15.46)], range(10, 101, 10)),   # HNS 0 -> 1, cost 10
        _run("atari:Breakout", "none", [(0, 1.77), (100, 27.86)], [25, 50, 75, 100]),  # HNS 0 -> 1, cost 4
        _run("atari:Pong", "feature", [(0, -17.95), (100, -1.245)], [50]),            # HNS 0 -> .5
        _run("atari:Breakout", "feature", [(0, 1.77), (100, 1.77)], []),              # HNS 0
    ]


def test_atari_summary_by_hand(atari_runs):
    s = plots.atari_summary(atari_runs, points=11)  # grid 0, 10, ..., 100
    np.testing.assert_allclose(s["None"]["steps"], np.arange(0, 101, 10))
    # mean HNS over the two games: None rises 0 -> 1; Feature (.5 t/100 + 0) / 2 -> .25 at the end
    np.testing.assert_allclose(s["None"]["hns"], np.linspace(0, 1, 11), atol=1e-12)
    np.testing.assert_allclose(s["Feature"]["hns"][[0, 5, 10]], [0.0, 0.125, 0.25], atol=1e-12)
    # cost / None's final cost per game, then the mean over games:
    # at 60: None (6/10 + 2/4)/2 = .55; Feature (1/10 + 0)/2 = .05; at 40: Feature 0
    np.testing.assert_allclose(s["None"]["cost"][[4, 6, 10]], [(0.4 + 0.25) / 2, 0.55, 1.0])
    np.testing.assert_allclose(s["Feature"]["cost"][[4, 6, 10]], [0.0, 0.05, 0.05])
    assert s["Feature"]["games"] == 2


def test_atari_summary_needs_none_for_every_game(atari_runs):
    with pytest.raises(LsrlError, match="Breakout"):
        plots.atari_summary([r for r in atari_runs if r.config.env != "atari:Breakout"
                             or r.config.criterion != "none"])
    with pytest.raises(LsrlError, match="Atari runs"):
        plots.atari_summary([_run("gymic", "none", [(0, 1), (100, 2)], [5])])


def test_figures_are_drawn(atari_runs, tmp_path):
    fig = plots.plot_atari_summary(atari_runs, tmp_path / "fig3.png")
    assert len(fig.axes) == 2 and fig.axes[1].get_yscale() == "symlog"
    assert (tmp_path / "fig3.png").stat().st_size > 10_000
    fig = plots.plot_grid(atari_runs, envs=["atari:Breakout", "atari:Pong"], path=tmp_path / "fig4.png", ncols=2)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == ["Breakout", "Pong"]
    assert sum(ax.get_yscale() == "symlog" for ax in fig.axes) == 2  # one cost panel per game
    # each reward panel holds one line per criterion
    assert [len(ax.get_lines()) for ax in fig.axes if ax.get_title()] == [2, 2]
    with pytest.raises(LsrlError, match="Seaquest"):
        plots.plot_grid(atari_runs, envs=["atari:Seaquest"])
    record = UpdateDifferences(np.arange(10, 110, 10), np.linspace(0, 1, 10), np.linspace(1, 0.9, 10))
    fig = plots.plot_update_differences(record, tmp_path / "fig2.png", smooth=3)
    assert len(fig.axes[0].get_lines()) == 4  # raw and smoothed, for both series


def test_step_axes_read_in_thousands_and_millions(atari_runs):
    assert [plots.step_label(x) for x in (0, 500, 20_000, 100_000, 1_500_000, 3_000_000)] == \
        ["0", "500", "20K", "100K", "1.5M", "3M"]
    fig = plots.plot_grid(atari_runs, envs=["atari:Breakout", "atari:Pong"], ncols=2)
    bottom = [ax for ax in fig.axes if ax.get_xlabel() == "env steps"]
    assert len(bottom) == 2
    assert {ax.xaxis.get_major_formatter()(50_000, 0) for ax in fig.axes} == {"50K"}  # reward panels too


def test_the_grid_legend_names_every_criterion_of_any_panel_in_the_papers_order(atari_runs):
    """A benchmark under way: the first panel lacks criteria another has, and the runs load
    alphabetically; the shared legend still lists them all, None first, as the paper orders them."""
    runs = [_run("atari:Breakout", "fix", [(0, 2.0), (100, 3.0)], [50, 100])] + [
        r for r in atari_runs if not (r.config.env == "atari:Breakout" and r.config.criterion == "feature")]
    fig = plots.plot_grid(runs, envs=["atari:Breakout", "atari:Pong"], ncols=2)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["None", "FIX_100", "Feature"]
    colors = {t.get_text(): h.get_color() for t, h in zip(fig.legends[0].get_texts(), fig.legends[0].legend_handles)}
    assert colors["Feature"] == plots.color_of(next(r for r in runs if r.config.criterion == "feature"))
    pong_feature = next(ax for ax in fig.axes if ax.get_title() == "Pong").get_lines()[1]
    assert pong_feature.get_label() == "Feature" and pong_feature.get_color() == colors["Feature"]


def test_domain_table_reports_hns_for_atari(atari_runs):
    from lsrl_lab.results import format_domain_table, summarize_domain
    rows = {r["criterion"]: r for r in summarize_domain(atari_runs)}
    # R = last 10% of the curve (the final evaluation): None at human on both games -> HNS 1;
    # Feature: Pong .5, Breakout 0 -> mean .25, median .25
    assert (rows["none"]["hns_mean"], rows["none"]["hns_median"]) == pytest.approx((1.0, 1.0))
    assert (rows["feature"]["hns_mean"], rows["feature"]["hns_median"]) == pytest.approx((0.25, 0.25))
    # cost relative to None per game: Pong 1/10, Breakout 0/4 -> .05
    assert rows["feature"]["cost_vs_reference"] == pytest.approx(0.05)
    assert "mean HNS" in format_domain_table(list(rows.values()))


def test_atari_rsi_score_scale_is_explicit_and_can_flip_the_reward_test():
    from lsrl_lab.results import summarize_domain
    # Pong, random -17.95, human 15.46. None ends at -1 (raw) = HNS 0.507; Feature at -1.5 = HNS 0.492.
    # raw: -1.5 > 1.2 x -1 = -1.2 fails; hns: 0.492 > 0.8 x 0.507 = 0.406 passes
    runs = [_run("atari:Pong", "none", [(0, -21.0), (100, -1.0)], range(10, 101, 10)),
            _run("atari:Pong", "feature", [(0, -21.0), (100, -1.5)], [50])]
    raw = {r["criterion"]: r for r in summarize_domain(runs)}
    hns = {r["criterion"]: r for r in summarize_domain(runs, score="hns")}
    assert raw["feature"]["rsi"] == 0.0
    assert hns["feature"]["rsi"] == pytest.approx(np.log(10.0))
    with pytest.raises(LsrlError, match="score must be 'raw' or 'hns'"):
        summarize_domain(runs, score="normalised")
    with pytest.raises(LsrlError, match="Atari games only"):
        summarize_domain([_run("gymic", "none", [(0, 1.0), (100, 2.0)], [10])], score="hns")


def test_coinciding_curves_are_named_in_the_legend_and_the_panels():
    """On GYMIC, Visitation's runs are None's exactly: its line hid under None's and nothing said so."""
    curve, switches = [(0, 1.0), (50, 2.0), (100, 3.0)], [10, 20, 30]
    runs = [_run("gymic", "none", curve, switches), _run("gymic", "visitation", curve, switches),
            _run("gymic", "fix", curve, [50, 100])]
    assert plots.identical_groups(plots._group(runs)) == [["None", "Visitation"]]
    fig = plots.plot_comparison(runs)
    assert "None = Visitation (identical)" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    fig = plots.plot_grid(runs + [_run("atari:Pong", "none", curve, switches),
                                  _run("atari:Pong", "visitation", curve, [10])], ncols=2)
    notes = {ax.get_title(): [t.get_text() for t in ax.texts] for ax in fig.axes if ax.get_title()}
    assert notes == {"gymic": ["None = Visitation (identical)"], "Pong": []}
    fig = plots.plot_comparison(runs[::2])  # nothing coincides: no note
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["None", "FIX_100"]


def test_a_zero_switching_cost_is_drawn_on_the_cost_axis(atari_runs):
    """A run that never switched was drawn at 0.8 on a log axis, below the axis's 1: now the cost axes
    are linear below 1 (symlog), and 0 is their bottom."""
    runs = [_run("gymic", "none", [(0, 1.0), (100, 2.0)], [10, 20]), _run("gymic", "fix", [(0, 1.0), (100, 2.0)], [])]
    bottom = plots.plot_comparison(runs).axes[1]
    never = next(line for line in bottom.get_lines() if line.get_label() == "FIX_100")
    assert bottom.get_yscale() == "symlog" and bottom.get_ylim()[0] == 0
    assert set(never.get_ydata()) == {0.0}
    right = plots.plot_atari_summary(atari_runs).axes[1]  # Feature: no switch before step 50
    feature = next(line for line in right.get_lines() if line.get_label() == "Feature")
    assert right.get_yscale() == "symlog" and right.get_ylim()[0] == 0 and feature.get_ydata().min() == 0


def test_an_ablation_row_is_dashed_in_its_criterions_colour():
    """Info's text form ("info-text") shares Info's colour; solid beside dashed tells them apart."""
    runs = [_run("gymic", "none", [(0, 1.0), (100, 2.0)], [10, 20]),
            _run("gymic", "info", [(0, 1.0), (100, 3.0)], [50])]
    text = _run("gymic", "info", [(0, 1.0), (100, 1.5)], [])
    text.config = make_config(env="gymic", criterion="info", preset="smoke", total_steps=100, learning_starts=0,
                              form="text")
    for ax in plots.plot_comparison(runs + [text]).axes:
        style = {line.get_label(): (line.get_color(), line.get_linestyle()) for line in ax.get_lines()}
        assert style["Info"][1] == "-" and style["Info (text)"] == (style["Info"][0], "--")
