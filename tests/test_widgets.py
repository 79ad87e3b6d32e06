"""lsrl_lab.widgets: hand-worked threshold replays, and the explorer's headless fallback (Agg backend)."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import lsrl_lab  # noqa: E402
from lsrl_lab import widgets  # noqa: E402
from lsrl_lab.errors import LsrlError  # noqa: E402
from lsrl_lab.runs import RunResult  # noqa: E402

# Env steps are after the smoke preset's warm-up (400 env steps; updates at 404, 408, ...), so that
# the fake runs below could have switched there.
# A feature trace worked by hand: sim(B) at five resets.
FEATURE_TRACE = np.array([[410, 0.990], [420, 0.960], [430, 0.970], [440, 0.985], [450, 0.950]])
# A policy trace: mismatch ratio delta every 32 env steps.
POLICY_TRACE = np.array([[416, 0.25], [448, 0.50], [480, 0.75], [512, 0.40]])


def fake_run(criterion="feature", trace=FEATURE_TRACE, switches=(420, 430, 450), **params):
    """A RunResult built by hand (no training): the explorer needs only config, trace and switches."""
    config = lsrl_lab.make_config(env="gymic", criterion=criterion, preset="smoke", **params)
    n = len(switches)
    return RunResult(config=config, switch_steps=np.asarray(switches, dtype=np.int64),
                     switch_forced=np.zeros(n, dtype=bool), switch_statistic=np.full(n, np.nan),
                     eval_curve=np.array([[0.0, 13.0], [2000.0, 14.0]]), episode_returns=np.zeros((0, 2)),
                     trace=np.asarray(trace, dtype=np.float64).reshape(-1, 2))


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# --- replay_threshold, by hand ---------------------------------------------------------------------
def test_le_rule_is_inclusive():
    steps, count = widgets.replay_threshold(FEATURE_TRACE, 0.97, "le")
    assert steps.tolist() == [420, 430, 450] and count == 3          # 0.96, 0.97 (equal), 0.95


def test_le_rule_stricter_threshold_switches_less():
    assert widgets.replay_threshold(FEATURE_TRACE, 0.955, "le").steps.tolist() == [450]
    assert widgets.replay_threshold(FEATURE_TRACE, 0.90, "le").count == 0
    assert widgets.replay_threshold(FEATURE_TRACE, 1.0, "le").count == 5


def test_ge_rule_is_inclusive():
    rep = widgets.replay_threshold(POLICY_TRACE, 0.5, "ge")
    assert rep.steps.tolist() == [448, 480] and rep.count == 2    # 0.50 (equal), 0.75
    assert widgets.replay_threshold(POLICY_TRACE, 0.25, "ge").count == 4
    assert widgets.replay_threshold(POLICY_TRACE, 0.8, "ge").count == 0


def test_no_switch_without_an_update_since_the_last_one():
    # info-like growth factors: fires at 10 (before any update), 20, 30, 31 (no update in (30, 31])
    trace = [[10, 2.5], [20, 2.2], [30, 2.1], [31, 2.4], [40, 1.5]]
    assert widgets.replay_threshold(trace, 2.0, "ge").steps.tolist() == [10, 20, 30, 31]
    rep = widgets.replay_threshold(trace, 2.0, "ge", update_steps=[12, 16, 24, 28, 32])
    assert rep.steps.tolist() == [20, 30] and rep.count == 2


def test_update_schedule_of_a_smoke_config():
    cfg = lsrl_lab.make_config(env="gymic", criterion="info", preset="smoke")
    steps = widgets.update_schedule(cfg)                 # learning_starts 400, one update per 4 env steps
    assert steps[0] == 404 and steps[-1] == 2000 and len(steps) == 400 and set(np.diff(steps)) == {4}
    sac = lsrl_lab.make_config(env="mujoco:Hopper", criterion="info", preset="smoke")
    # learning_starts 500, a burst of 50 updates every 50 env steps
    np.testing.assert_array_equal(widgets.update_schedule(sac), np.arange(550, 2001, 50))


def test_steps_are_integer_env_steps():
    rep = widgets.replay_threshold(FEATURE_TRACE, 0.97, "le")
    assert rep.steps.dtype == np.int64 and isinstance(rep.count, int)


def test_empty_trace_and_nan_never_switch():
    rep = widgets.replay_threshold(np.zeros((0, 2)), 0.97, "le")
    assert rep.count == 0 and rep.steps.shape == (0,)
    assert widgets.replay_threshold([[5, np.nan], [6, 0.1]], 0.5, "le").steps.tolist() == [6]
    assert widgets.replay_threshold([[5, np.nan]], 0.5, "ge").count == 0


def test_bad_rule_and_bad_shape_are_clear_errors():
    with pytest.raises(LsrlError, match="rule"):
        widgets.replay_threshold(FEATURE_TRACE, 0.97, "<=")
    with pytest.raises(LsrlError, match="shape"):
        widgets.replay_threshold(np.zeros((3, 3)), 0.97, "le")


def test_first_divergence():
    assert widgets.first_divergence([20, 30, 50], [20, 30, 50]) is None
    assert widgets.first_divergence([20, 50], [20, 30, 50]) == 30      # the replay skips 30
    assert widgets.first_divergence([20, 25, 30], [20, 30]) == 25      # the replay adds 25
    assert widgets.first_divergence([], [40]) == 40


def test_replay_at_the_runs_own_threshold_reproduces_its_switches():
    run = fake_run(sigma_f=0.97)
    rule, own = widgets.criterion_rule(run)
    assert (rule, own) == ("le", 0.97)
    rep = widgets.replay_threshold(run.trace, own, rule, update_steps=widgets.update_schedule(run.config))
    assert widgets.first_divergence(rep.steps, run.switch_steps) is None


def test_criterion_rule():
    assert widgets.criterion_rule(fake_run("policy", POLICY_TRACE, (448, 480), sigma_p=0.5)) == ("ge", 0.5)
    assert widgets.criterion_rule(fake_run("info", [[401, 1.0], [404, 2.5]], (404,))) == ("ge", 2.0)
    with pytest.raises(LsrlError, match="no threshold"):
        widgets.criterion_rule(fake_run("visitation", [[1, 1.0]], (1,)))


# --- figures and the explorer, headless ------------------------------------------------------------
def test_plot_threshold_replay_legend_counts():
    ax = widgets.plot_threshold_replay(fake_run(sigma_f=0.97), [0.955, 0.97, 0.98])
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("0.955: 1 switches (exact to step 420)") for t in texts)
    assert any(t.startswith("0.97: 3 switches (= recorded)") for t in texts)
    assert any(t.startswith("0.98: 3 switches") for t in texts)


def test_plot_threshold_replay_on_a_bare_trace_needs_a_rule():
    ax = widgets.plot_threshold_replay(POLICY_TRACE, [0.5], "ge")
    assert "2 switches" in ax.get_legend().get_texts()[1].get_text()
    with pytest.raises(LsrlError, match="rule"):
        widgets.plot_threshold_replay(POLICY_TRACE, [0.5])


def test_plot_threshold_replay_draws_on_a_given_axes():
    fig, ax = plt.subplots()
    assert widgets.plot_threshold_replay(FEATURE_TRACE, [0.97], "le", ax=ax) is ax


def test_explorer_falls_back_to_static_under_pytest(monkeypatch):
    monkeypatch.delenv("LSRL_SMOKE", raising=False)
    assert not widgets.interactive_available()           # PYTEST_CURRENT_TEST is set
    explorer = widgets.threshold_explorer(fake_run(sigma_f=0.97))
    assert explorer.mode == "static" and explorer.widget is None
    assert explorer.figure.axes and explorer.rule == "le"
    labels = [t.get_text() for t in explorer.figure.axes[0].get_legend().get_texts()]
    assert any(t.startswith("0.97: 3 switches") for t in labels)


def test_explorer_static_under_smoke(monkeypatch):
    monkeypatch.setenv("LSRL_SMOKE", "1")
    assert not widgets.interactive_available()
    assert widgets.threshold_explorer(fake_run("policy", POLICY_TRACE, (448, 480), sigma_p=0.5)).mode == "static"


def test_explorer_forced_interactive_without_a_kernel_never_crashes():
    import importlib.util
    explorer = widgets.threshold_explorer(fake_run(sigma_f=0.97), interactive=True)
    has_widgets = importlib.util.find_spec("ipywidgets") is not None   # the dev extra has it
    assert explorer.mode == ("interactive" if has_widgets else "static")
    assert (explorer.widget is not None) == has_widgets
    labels = [t.get_text() for t in explorer.figure.axes[0].get_legend().get_texts()]
    assert any(t.startswith("0.97: 3 switches") for t in labels)     # drawn at the run's own threshold


def test_explorer_on_an_empty_trace_and_a_visitation_run():
    assert widgets.threshold_explorer(fake_run(trace=np.zeros((0, 2)), switches=())).mode == "static"
    with pytest.raises(LsrlError):
        widgets.threshold_explorer(fake_run("visitation", [[1, 1.0]], (1,)))
