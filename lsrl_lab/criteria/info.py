"""Information-matrix switching: deploy when lambda_min(Lambda_h) doubles (Sec. 4.4, Alg. 2; protocol §2).

Lambda_h = lambda I + sum psi psi^T over the visits at episode timestep h, psi(x, a) = [phi(x), a]. The
paper leaves lambda, k and a zero or missing reference open, so three named forms are offered (`form`):

- "rainbow", the GYMIC and Atari default (the authors' Rainbow code): psi = [A g(x); a] with the raw
  projection, no lambda I, one Lambda per bucket of 10 timesteps accumulated from the first env step.
  Once learning has started the current bucket is checked at its last timestep and at episode ends;
  it flags when it has no reference, a zero one, or lambda_min has doubled since it, and a flag stores
  that bucket's reference (only that bucket's). A flag that comes with no update since the last
  deployment waits for the next update, as visitation's does.
- "sac", the MuJoCo default (the authors' SAC code, its info-det runs): psi = B [x; a] (raw, joint), the
  same buckets and per-bucket references, flagging when det(Lambda_b + I) has at least doubled (or the
  bucket has no reference); checked, once learning has started, at a bucket's last timestep (the code's
  1-based episode step a multiple of 10) and at episode ends. A flag deploys at once (the SAC code holds
  nothing; with no update since the last deployment, Eq. 1 counts no switch).
- "text", the paper's text: lambda = 1, phi(x) = sign(A g(x)), one matrix per timestep, checked at every
  step against the value Lambda_h had at the previous switch (of any cause). Lambda_h only changes when
  h is visited, so that reference is taken lazily: on the first visit of h after a switch, the value
  cached at h's last visit is the value it had at that switch; an h never visited before the previous
  switch had Lambda_h = lambda I then, so its reference is stat(lambda I). With lambda > 0 it rarely
  fires: lambda_min stays lambda until Lambda_h has seen dim independent psi.

lam, bucket, statistic, signed and joint default to their form's values and can be set on any form;
new_bucket_switch (switch on every newly reached h) belongs to the text form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import is_count, require
from ..hashing import SimHash
from .base import Criterion, Decision, StepInfo, Threshold
from .functional import bucket_check_due, doubled, growth, log_det_plus_identity, min_eigenvalue
from .registry import register

STATISTICS = ("min_eig", "det")


@dataclass(frozen=True)
class Form:
    """One named form of the info criterion: its parameter values and when it checks."""

    lam: float
    bucket: int
    statistic: str
    signed: bool
    joint: bool
    check: str
    """"step" (every step, references at the last switch) or "end" (a bucket's last step and episode
    ends, per-bucket references stored at their own flags; functional.bucket_check_due)."""
    after_learning: bool = False
    """Check only once the online net has had an update."""
    hold: bool = False
    """Keep a flag that comes with no update since the last deployment until the next update."""


FORMS = {
    "text": Form(lam=1.0, bucket=1, statistic="min_eig", signed=True, joint=False, check="step"),
    "rainbow": Form(lam=0.0, bucket=10, statistic="min_eig", signed=False, joint=False, check="end",
                    after_learning=True, hold=True),
    "sac": Form(lam=0.0, bucket=10, statistic="det", signed=False, joint=True, check="end", after_learning=True),
}
FORM_PARAMS = ("lam", "bucket", "statistic", "signed", "joint")


@register
@dataclass
class Info(Criterion):
    """The statistic traced is the growth factor since the reference: value/ref (min_eig) or det ratio
    (inf where there is no reference, or a zero one)."""

    name = "info"
    label = "Info"
    order = 5
    color = "#9467bd"
    threshold = Threshold("ge", fixed=2.0)  # the traced growth factor doubles
    defaults = {"gymic": {"form": "rainbow"}, "atari": {"form": "rainbow"}, "mujoco": {"form": "sac"}}
    form: str = "text"
    """"rainbow" / "sac" (the authors' code; the per-domain defaults) or "text" (the paper's text)."""
    lam: float | None = None
    """lambda of the lambda I regulariser (None: the form's, 1 for text, 0 for the authors' forms)."""
    bucket: int | None = None
    """Episode timesteps per Lambda (None: the form's, 1 for text, 10 for the authors' forms)."""
    statistic: str | None = None
    """"min_eig" (lambda_min of Lambda doubles) or "det" (log det(sum psi psi^T + I) rises by ln 2, whatever
    lam); None: the form's ("det" for "sac")."""
    hash_dim: int = 32
    """k, the length of phi(x)."""
    signed: bool | None = None
    """phi = sign(A g(x)) (text) or the raw projection A g(x) (False, the authors' code); None: the form's."""
    new_bucket_switch: bool = False
    """Text form: also switch whenever a never-seen h is reached (the authors' forms flag a bucket that has
    no reference anyway)."""
    joint: bool | None = None
    """psi = phi([x; a]), one projection of state and action together (the authors' SAC code), instead of
    [phi(x), a]; None: the form's."""

    def __post_init__(self):
        require(self.form in FORMS, f"form must be one of {', '.join(FORMS)}, got {self.form!r}")
        for name in FORM_PARAMS:
            if getattr(self, name) is None:
                setattr(self, name, getattr(FORMS[self.form], name))
        # the fields that may be None are type-checked here (errors.check_types checks plain types only)
        require(isinstance(self.lam, (int, float, np.integer, np.floating)) and not isinstance(self.lam, bool)
                and self.lam >= 0, f"lam must be a number >= 0, got {self.lam!r} (e.g. --set lam=1.0)")
        for name in ("signed", "joint"):
            require(isinstance(getattr(self, name), (bool, np.bool_)),
                    f"{name} must be true or false, got {getattr(self, name)!r} (e.g. --set {name}=false)")
        require(is_count(self.bucket), f"bucket must be a positive integer number of timesteps, got {self.bucket!r}")
        require(self.statistic in STATISTICS,
                f"statistic must be one of {', '.join(STATISTICS)}, got {self.statistic!r}")
        require(is_count(self.hash_dim) and self.hash_dim <= 63,
                f"hash_dim must be an integer from 1 to 63, got {self.hash_dim!r}")
        require(self.form == "text" or not self.new_bucket_switch,
                f"new_bucket_switch belongs to form='text' (form {self.form!r} flags a bucket with no "
                f"reference anyway)")

    @classmethod
    def display_label(cls, params) -> str:
        return "Info (text)" if params.get("form") == "text" else cls.label

    @classmethod
    def variant(cls, params) -> str:
        return "text" if params.get("form") == "text" else ""

    def bind(self, view, rng) -> None:
        super().bind(view, rng)
        self.hash = SimHash(view.obs_dim + (view.action_dim if self.joint else 0), self.hash_dim, rng)
        self.reset_matrices(self.hash_dim + (0 if self.joint else view.action_dim))

    def reset_matrices(self, dim: int) -> None:
        """Start every bucket from Lambda = lambda I (min_eig) or from an empty sum (det); also used by the
        lessons and tests without an agent."""
        self.dim = dim
        self.matrices: dict[int, np.ndarray] = {}
        self.visits: dict[int, int] = {}       # psi added to each bucket's Lambda
        self.value: dict[int, float] = {}      # text: stat(Lambda_h) as of h's last visit
        self.reference: dict[int, float] = {}  # text: stat(Lambda_h) at the previous switch; else at its last flag
        self.seen_at: dict[int, int] = {}      # text: switches counted when h was last visited
        self.switches = 0
        self.learning = self.pending = False   # authors' forms: an update seen; a flag waiting for one
        self._start = self.lam * np.eye(dim) if self.statistic == "min_eig" else np.zeros((dim, dim))

    def psi(self, obs, action) -> np.ndarray:
        a = self.view.action_vector(action)
        x = np.concatenate([np.ravel(obs), a]) if self.joint else obs
        phi = self.hash.signs(x) if self.signed else self.hash.project(x)
        return (phi if self.joint else np.concatenate([phi, a])).astype(np.float64)

    def _add(self, b: int, psi: np.ndarray) -> bool:
        """Add psi psi^T to bucket b's Lambda; whether b is new."""
        new = b not in self.matrices
        if new:
            self.matrices[b], self.visits[b] = self._start.copy(), 0
        self.matrices[b] += np.outer(psi, psi)
        self.visits[b] += 1
        return new

    def _stat(self, b: int) -> float:
        m = self.matrices[b] if b in self.matrices else self._start
        if self.statistic == "det":
            return log_det_plus_identity(m)
        return min_eigenvalue(m, terms=self.visits.get(b, 0))

    def observe_psi(self, h: int, psi: np.ndarray) -> Decision:
        """Text form: add psi psi^T to Lambda_h's bucket and apply the doubling rule against its lazy reference."""
        b = h // self.bucket
        if b not in self.matrices:
            self.value[b] = self.reference[b] = self._stat(b)
        elif self.seen_at[b] < self.switches:  # a switch since h's last visit: Lambda_h is as it was then
            self.reference[b] = self.value[b]
        self.seen_at[b] = self.switches
        new = self._add(b, psi)
        v = self.value[b] = self._stat(b)
        ref = self.reference[b]
        return Decision(doubled(v, ref, self.statistic) or (new and self.new_bucket_switch),
                        statistic=growth(v, ref, self.statistic))

    def observe_step(self, t: StepInfo, psi: np.ndarray) -> Decision:
        """One env step with this psi, in any form (`decide` with psi given; the tests feed it directly).

        Authors' forms: add psi psi^T to the current bucket; when a check is due, flag if the bucket has no
        reference, a zero one, or has doubled since it, and store its reference at the flag.
        """
        form = FORMS[self.form]
        if form.check == "step":
            return self.observe_psi(t.h, psi)
        b = t.h // self.bucket
        self._add(b, psi)
        self.learning |= t.updates_since_deploy > 0
        flag, statistic = False, None
        if (self.learning or not form.after_learning) and bucket_check_due(t.h, t.episode_end, self.bucket):
            v, ref = self._stat(b), self.reference.get(b)
            statistic, flag = growth(v, ref, self.statistic), doubled(v, ref, self.statistic)
            if flag:
                self.reference[b] = v
        fire = flag or self.pending
        self.pending = form.hold and fire and t.updates_since_deploy == 0
        return Decision(fire and not self.pending, statistic=statistic)

    def decide(self, t: StepInfo) -> Decision:
        return self.observe_step(t, self.psi(t.obs, t.action))

    def on_switch(self, step: int) -> None:
        self.switches += 1

    _STATE = ("matrices", "visits", "value", "reference", "seen_at", "switches", "learning", "pending")

    def state_dict(self) -> dict:
        return {name: getattr(self, name) for name in self._STATE}

    def load_state_dict(self, state: dict) -> None:
        for name in self._STATE:
            if name in state:  # checkpoints from before visits / learning / pending keep their defaults
                setattr(self, name, state[name])
        for b in self.matrices:
            self.visits.setdefault(b, 0)
