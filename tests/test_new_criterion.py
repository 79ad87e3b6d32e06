"""A seventh criterion is one new class: registered in a test, it appears in make_config, `compare`'s RSI
table (in its paper-order place), the figures (its label and colour) and the threshold explorer, with no
other module touched (protocol §2)."""

from dataclasses import dataclass

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import lsrl_lab  # noqa: E402
from lsrl_lab import criteria, plots, widgets  # noqa: E402
from lsrl_lab.cli import main  # noqa: E402
from lsrl_lab.criteria.base import Criterion, Decision, Threshold  # noqa: E402
from lsrl_lab.results import format_table, summarize  # noqa: E402


@dataclass
class Coin(Criterion):
    """Deploy when a uniform draw u falls at or below p: a toy with a threshold to replay."""

    name = "coin"
    label = "Coin"
    order = 6
    color = "#8c564b"
    threshold = Threshold("le", "p")
    defaults = {"gymic": {"p": 0.05}}
    p: float = 0.5
    """Probability of a switch at each env step."""

    def decide(self, t):
        u = float(self.rng.random())
        return Decision(u <= self.p, statistic=u)


@pytest.fixture
def coin():
    criteria.register(Coin)
    yield Coin
    criteria.unregister("coin")


def test_registry_order_comes_from_the_classes_not_from_imports(coin):
    assert criteria.available() == ["none", "fix", "policy", "feature", "visitation", "info", "coin"]
    first = criteria.get("none")
    criteria.unregister("none")
    criteria.register(first)              # registered last, still listed first
    assert criteria.available()[0] == "none"
    with pytest.raises(lsrl_lab.errors.LsrlError, match="registered already"):
        criteria.register(dataclass(type("Other", (Coin,), {"__annotations__": {}})))


def test_a_registered_criterion_runs_through_compare_tables_figures_and_explorer(coin, tmp_path, capsys):
    cfg = lsrl_lab.make_config("gymic", "coin", preset="smoke", total_steps=800, learning_starts=200)
    assert cfg.criterion_params == {"p": 0.05}                        # its own per-domain default
    assert main(["compare", "--env", "gymic", "--criteria", "none,coin", "--preset", "smoke", "--jobs", "1",
                 "--out", str(tmp_path), "--set", "total_steps=800", "learning_starts=200"]) == 0
    printed = capsys.readouterr().out
    assert "coin" in printed and (tmp_path / "comparison.png").is_file()
    results = lsrl_lab.load_runs(tmp_path)
    rows = summarize(results)
    assert [r["criterion"] for r in rows] == ["none", "coin"] and "coin" in format_table(rows)
    run = next(r for r in results if r.config.criterion == "coin")
    assert run.switching_cost > 0 and run.trace.shape[0] == 800

    fig = plots.plot_comparison(results)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert set(lines) == {"None", "Coin"} and lines["Coin"].get_color() == "#8c564b"

    assert widgets.criterion_rule(run) == ("le", 0.05)
    explorer = widgets.threshold_explorer(run, interactive=False)
    assert explorer.mode == "static" and explorer.rule == "le"
    replay = widgets.replay_threshold(run.trace, 0.05, "le", update_steps=widgets.update_schedule(run.config))
    np.testing.assert_array_equal(replay.steps, run.switch_steps)     # its own threshold reproduces its log
