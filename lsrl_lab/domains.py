"""The domains of the benchmark, each described once, by its own module (docs/protocol.md §4).

A `Domain` is everything the library knows about a family of tasks: its tasks and their canonical names,
how to make an env, which agent plays it, its presets, the unit its steps are counted in, the figures a
report draws for it and, where the paper reports one, a human-normalised score. Each domain's module
registers its own (`envs/gymic.py`, `envs/atari.py`, `envs/mujoco.py`) and the rest of the library reads
only this registry, so a new domain is one `register(Domain(...))` and touches no other module
(tests/test_new_domain.py registers a CartPole domain played by Rainbow).

Env names are "<domain>:<Task>" ("atari:Pong", "mujoco:Hopper"), or the domain's bare name for a domain of
one env ("gymic"). Every env a domain's `make_env` returns exposes `get_state()` and `set_state(state)`,
its whole state for a checkpoint (docs/checkpoints.md); one that does not is run with checkpoint_every=0.
The built-in domains' modules are imported on first use (`registry.Registry`): `names()` imports nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import LsrlError
from .names import close_matches, name_key
from .registry import Registry

__all__ = ["Domain", "Figure", "register", "unregister", "names", "get", "of", "canonical_env", "domain_of",
           "make_env"]


@dataclass(frozen=True)
class Figure:
    """One figure of a domain's report: `lsrl_lab.plots.<plot>(runs, path=..., title=..., **options)`."""

    file: str
    """File name in the report folder, e.g. "fig1_gymic.png"."""
    title: str
    """Title; the runs' budget is appended in brackets."""
    plot: str = "plot_grid"
    """The function of `lsrl_lab.plots` that draws it."""
    options: Mapping[str, Any] = field(default_factory=dict)
    """Its other keyword arguments (e.g. ncols)."""


    def draw(self, runs: list, path: Path, title: str):
        """Draw it from these runs into `path`; returns the matplotlib figure."""
        from . import plots
        return getattr(plots, self.plot)(runs, path=path, title=title, **self.options)


@dataclass(frozen=True)
class Domain:
    """A family of tasks the benchmark runs (see the module docstring)."""

    name: str
    """The prefix of its env names ("atari"), or the one env's name ("gymic")."""
    agent: str
    """The agent that plays it, by its name in `lsrl_lab.agents` ("rainbow", "sac")."""
    make: Callable[[str, bool], Any]
    """make(task, evaluation) -> a fresh env ("" is the task of a one-env domain)."""
    presets: Callable[[], Mapping[str, Any]]
    """presets() -> {preset name: config.Preset}; called when a config is made (it may import the agent)."""
    tasks: tuple[str, ...] = ()
    """Its tasks, canonically spelled; () for a domain that is one env, named like the domain."""
    resolve: Callable[[str], str] | None = None
    """resolve(task in any spelling) -> canonical task, LsrlError if unknown (default: `tasks` by name_key)."""
    naming: str = ""
    """How to name its envs, for error messages ("'atari:<Game>' with one of the 56 games ...")."""
    step_unit: str = "env steps"
    """What its steps count ("agent steps" on Atari: 4 frames each)."""
    figures: tuple[Figure, ...] = ()
    """A report's figures; none: reward and switching-cost curves per task (`plots.plot_grid`)."""
    human_score: Callable[[str, float], float] | None = None
    """human_score(task, raw R) -> human-normalised R, where the domain has one (Atari)."""
    task_overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Agent values per task from the paper's tables, on top of every preset ({"Humanoid": {"alpha": 0.05}})."""
    requires: tuple[str, ...] = ()
    """Modules its pip extra brings, checked before a batch starts (("ale_py", "cv2"))."""

    def report_figures(self) -> tuple[Figure, ...]:
        """Its figures; where it names none, its reward and switching-cost curves per task."""
        return self.figures or (Figure(f"grid_{self.name}.png", self.name, "plot_grid", {"ncols": 3}),)

    def task(self, name: str) -> str:
        """The canonical spelling of one of its tasks."""
        if self.resolve is not None:
            return self.resolve(name)
        by_key = {name_key(t): t for t in self.tasks}
        key = name_key(name)
        if key not in by_key:
            close = close_matches(name, self.tasks)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise LsrlError(f"unknown {self.name} task {name!r}{hint}; choose one of: {', '.join(self.tasks)}")
        return by_key[key]

    def env(self, task: str = "") -> str:
        """The env name of one of its tasks: "atari:Pong"; the domain's name for a one-env domain."""
        return f"{self.name}:{self.task(task)}" if self.tasks else self.name

    def envs(self, tasks=None) -> list[str]:
        """Env names of all its tasks, or of the named ones (any spelling, with or without the prefix)."""
        if not tasks:
            return [self.env(t) for t in self.tasks] if self.tasks else [self.name]
        named = [canonical_env(t if ":" in t or not self.tasks else f"{self.name}:{t}")
                 for t in map(str.strip, tasks) if t]
        other = [e for e in named if e.partition(":")[0] != self.name]
        if other:
            raise LsrlError(f"{', '.join(other)}: not an env of the {self.name} domain")
        return named


_DOMAINS = Registry("domain", Domain, {"gymic": "lsrl_lab.envs.gymic", "atari": "lsrl_lab.envs.atari",
                                        "mujoco": "lsrl_lab.envs.mujoco"})
unregister, names, get = _DOMAINS.unregister, _DOMAINS.names, _DOMAINS.get


def register(domain: Domain) -> Domain:
    """File a domain under its name (a second, different domain of that name is refused)."""
    if isinstance(domain, Domain) and (":" in domain.name or not domain.name.strip()):
        raise LsrlError(f"a domain name is one word without ':', got {domain.name!r}")
    return _DOMAINS.register(domain)


def canonical_env(name: str) -> str:
    """The canonical spelling of an env name: "gymic", "atari:Pong", "mujoco:HalfCheetah".

    Any case, and the data table's snake_case game names ("atari:montezuma_revenge").
    """
    if not isinstance(name, str) or not name.strip():
        raise LsrlError(f"env must be a name like 'gymic', 'atari:Pong' or 'mujoco:Hopper', got {name!r}")
    prefix, colon, task = name.strip().partition(":")
    domain = get(prefix.lower()) if prefix.lower() in names() else None
    if domain is not None and domain.tasks and task:  # "atari:pong"
        return domain.env(task)
    if domain is not None and not domain.tasks and not colon:  # "GYMIC"
        return domain.name
    hint = ""
    for other in map(get, names()):  # a bare game or task name: say which prefix it needs
        if other.tasks:
            try:
                hint = f"did you mean {other.env(name.strip())!r}? "
                break
            except LsrlError:
                pass
    usage = [d.naming or (f"'{d.name}'" if not d.tasks else f"'{d.name}:<Task>'") for d in map(get, names())]
    usage = ", ".join(usage[:-1]) + f", or {usage[-1]}" if len(usage) > 1 else usage[0]
    raise LsrlError(f"unknown env {name!r} ({hint}use {usage})")


def of(env: str) -> Domain:
    """The domain an env name belongs to."""
    return get(canonical_env(env).partition(":")[0])


def domain_of(env: str) -> str:
    """The name of the domain an env belongs to ("gymic", "atari", "mujoco"); presets are per domain."""
    return of(env).name


def make_env(name: str, evaluation: bool = False):
    """A fresh env for `name` ("gymic", "atari:Pong", "mujoco:Hopper"); `evaluation=True` the evaluation
    one (Atari: full games, no life-loss terminal)."""
    env = canonical_env(name)
    return of(env).make(env.partition(":")[2], evaluation)
