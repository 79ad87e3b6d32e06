"""Self-checks for the exercises: each compares a student's function with the library's reference.

One check per exercise step of `exercises/` (solutions in `solutions/`, built by `lsrl_lab.course`):

    from lsrl_lab import checks
    checks.check_fix(should_switch)          # prints "✓ FIX_n (should_switch): all 113 cases pass"

Every check runs the student's code on fresh random inputs (a numpy Generator seeded from entropy,
or from `seed=` to reproduce a failure) plus hand-picked edge cases, and either prints one ✓ line or
raises AssertionError naming the failing input, the expected value and the value it got (for arrays,
the first differing entry and its two values), with an invariant the answer breaks where one applies
(a probability mass that is not 1, a negative KL, ...). No answer makes a check crash: whatever the
student's code raises or returns, the failure is the check's own message. A stub that still raises
NotImplementedError fails with "... is not implemented yet". A failure is a `CheckFailure` (an
AssertionError) whose notebook traceback is its message alone, plus the student's own frames when their code
raised. The hunts' checks (ex05, ex09, ex10) reveal one more of their HUNT_HINTS with each failed try. The
checks call the library (criteria, metrics, hashing, agents) for the expected values; they never print the
reference's code.

Each check carries a catalogue of known mistakes, `MISTAKES[check name]` ("known mistakes" in engine.py):
a failing answer that behaves exactly like one of them, on every case of three seeds, is told
"known mistake: <hint>"; any other failure names no mistake. `compare` is the public helper to write a
new exercise's check with (docs/instructors.md).

| check | exercise | student's code | reference |
|---|---|---|---|
| check_fix | ex01 | `should_switch(k, n) -> bool` | `criteria.fix.Fix` |
| check_feature_similarity | ex01 | `batch_similarity(f_dep, f_onl) -> float` (torch tensors) | `functional.batch_similarity` |
| check_feature_criterion | ex01 | `feature_switch(sim, sigma_f) -> bool` | `criteria.feature.Feature.triggered` |
| check_rsi | ex02 | `rsi(reward, cost, ref_reward, ref_cost, sigma=0.2) -> float` | `metrics.rsi` |
| check_visitation | ex03 | `phi(A, x)`, `is_switch_count(n)`, `VisitationCounter(A).visit(obs, action)` | `hashing.SimHash`, `criteria.visitation.Visitation` |
| check_info | ex04 | `InfoSwitch(dim, lam).observe(h, psi)`, `.on_switch()` | `criteria.info.Info` |
| check_change_detector | ex05 | `snapshot(net)`, `changed(before, net) -> bool` | `torch.equal` on every tensor of `state_dict()` |
| check_silent_bug | ex05 | `deploy(deployed, online) -> nn.Module` | theta_dep <- theta_onl as a copy |
| check_c51_projection | ex06 | `project(next_probs, returns, discounts, support) -> (B, N)` | `agents.rainbow.project_distribution` |
| check_tanh_log_prob | ex07 | `log_prob(u, mean, log_std) -> (B,)` | `agents.sac.tanh_gaussian_log_prob` |
| check_gaussian_kl | ex08 | `kl(mean_p, log_std_p, mean_q, log_std_q)`, per dimension | `criteria.functional.gaussian_kl` |
| check_exact_values | ex09 | `exact_values(P, rewards, terminal, gamma) -> V` | a linear solve, V = 0 at terminal states |
| check_td_targets | ex09 | `td_targets(rewards, next_states, final_states, terminated, truncated, values, gamma)` | r + gamma V(final) (1 - terminated) |
| check_leak_detector | ex10 | `leaky_rows(stacked_ids) -> (T,) bool` | entries of another episode than the newest |
| check_frame_stacks | ex10 | `stack_frames(frames, episode_starts, k) -> (T, k, ...)` | `replay.FrameStack` |
| compare | yours | any pure function | yours (docs/instructors.md) |
| plugged_in | ex06, ex07, ex08 | swaps the student's function into the library for a real run | — |

Each exercise's checks, with their catalogues of known mistakes (and a hunt's HUNT_HINTS), live in the module
of this package named as the exercise, `lsrl_lab/checks/ex01_fix_and_feature.py` to `ex10_frame_stack_hunt.py`;
the machinery they share (`compare`, the recording and known-mistake matching, `CheckFailure`, `plugged_in`) in
`engine.py`. Each exercise's module registers its checks' known mistakes with `engine.register_mistakes`, the one
way to add one. tests/test_mistakes.py holds this table to the checks that exist.
"""

from .engine import HUNT_HINTS, MISTAKES, CheckFailure, compare, plugged_in
from .ex01_fix_and_feature import check_feature_criterion, check_feature_similarity, check_fix
from .ex02_rsi import check_rsi
from .ex03_visitation import check_visitation
from .ex04_info_matrix import check_info
from .ex05_silent_bug import check_change_detector, check_silent_bug
from .ex06_c51_projection import check_c51_projection
from .ex07_tanh_log_prob import check_tanh_log_prob
from .ex08_gaussian_kl import check_gaussian_kl
from .ex09_truncation_hunt import check_exact_values, check_td_targets
from .ex10_frame_stack_hunt import check_frame_stacks, check_leak_detector

__all__ = ["compare", "plugged_in", "check_fix", "check_feature_similarity", "check_feature_criterion", "check_rsi",
           "check_visitation", "check_info", "check_silent_bug", "check_c51_projection", "check_tanh_log_prob",
           "check_gaussian_kl", "check_exact_values", "check_td_targets", "check_change_detector",
           "check_frame_stacks", "check_leak_detector", "MISTAKES", "HUNT_HINTS", "CheckFailure"]
