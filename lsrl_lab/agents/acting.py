"""What the deployed network computed when it acted, kept for the criteria that compare it (docs/protocol.md §2).

Between two deployments the deployed network is fixed, and it acts on every state the loop visits: its
expected Q (Policy's deployed side) and its features (Feature's) on each recent state were computed at
acting time already. A criterion that asks for them (`deployed="acting"`, criteria/base.py) gets them from
this record instead of a second forward pass over its batch, which is about half the check's arithmetic.
A state acted on before the last deployment was seen by an older deployed network, so its entry no longer
counts and the check computes that row afresh. The values equal a recomputation up to the round-off of a
batch of 1 against a batch of many (tests/test_acting.py).

The record is indexed by replay slot: `act` stashes the outputs, `observe` commits them to the slot the
replay wrote, and `deployed_changed` (from `deploy`) makes every entry stale at once.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from ..interface import LAYERS, Draw
from .networks import pick_network


class ActingRecord:
    """The deployed network's outputs at chosen layers for the last `window` states it acted on."""

    def __init__(self, replay_capacity: int, device: torch.device):
        self.device = device
        self.window = 0
        self.layers: tuple[str, ...] = ()
        self._capacity = int(replay_capacity)
        self._values: dict[str, torch.Tensor] = {}
        self._stash: dict[str, torch.Tensor] | None = None
        self.generation = 0  # deployments so far: an entry counts only if made under the current one
        self._written = 0    # entries committed so far; the next goes to position _written % window
        self.hits = 0        # rows served from the record, and rows computed afresh (the benchmarks read them)
        self.misses = 0

    @property
    def active(self) -> bool:
        return bool(self.layers)

    def remember(self, layer: str, window: int) -> None:
        """Keep `layer` for the last `window` acted states (a criterion asks at bind, before the run starts)."""
        if self._written:
            raise RuntimeError("the acting record must be set up before the first step")
        self.layers = tuple(dict.fromkeys((*self.layers, layer)))
        self.window = max(self.window, min(int(window), self._capacity))
        self._slot_at = np.full(self.window, -1, dtype=np.int64)  # the replay slot each position holds
        self._gen_at = np.full(self.window, -1, dtype=np.int64)
        self._pos_of = np.full(self._capacity, -1, dtype=np.int64)  # and the position of each slot
        self._values.clear()

    # --- the agent's side -------------------------------------------------------------------------
    def stash(self, outputs: dict[str, torch.Tensor]) -> None:
        """`act`: the deployed network's (1, d) outputs at the remembered layers on the state it acts on."""
        self._stash = outputs

    def observed(self, slot: int, episode_ended: bool) -> None:
        """`observe`: the state just acted on went to replay slot `slot`; at an episode's end the replay
        wrote the final frame, which no network acted on, to the slot after it."""
        if self.active:
            self.commit(slot)
            if episode_ended:
                self.forget((slot + 1) % self._capacity)

    def commit(self, slot: int) -> None:
        """The stashed outputs belong to replay slot `slot` (with no stash the slot is forgotten)."""
        stash, self._stash = self._stash, None
        self.forget(slot)
        if stash is None:  # e.g. SAC's uniform warm-up actions: the deployed actor did not run
            return
        p = self._written % self.window
        old = self._slot_at[p]
        if old >= 0:
            self._pos_of[old] = -1
        for layer in self.layers:
            row = stash[layer].reshape(-1)
            if layer not in self._values:
                self._values[layer] = torch.empty((self.window, row.numel()), dtype=row.dtype, device=self.device)
            self._values[layer][p] = row
        self._slot_at[p], self._gen_at[p], self._pos_of[slot] = slot, self.generation, p
        self._written += 1

    def forget(self, slot: int) -> None:
        """Slot `slot` now holds something no deployed network acted on (an episode's final frame)."""
        p = self._pos_of[slot]
        if p >= 0:
            self._slot_at[p] = -1
            self._pos_of[slot] = -1

    def deployed_changed(self) -> None:
        """`deploy`: every entry was made by the previous deployed network."""
        self.generation += 1

    # --- the criterion's side (through the agent's `outputs`) ---------------------------------------
    def outputs(self, slots: np.ndarray, layer: str, compute: Callable[[np.ndarray], torch.Tensor]) -> torch.Tensor:
        """The deployed outputs at `layer` for the states at replay `slots`: the record's where it holds them
        under the current deployment, `compute(mask)` (a forward pass over the states where mask) for the rest."""
        p = self._pos_of[slots] if layer in self._values else np.full(len(slots), -1)
        held = (p >= 0) & (self._gen_at[np.maximum(p, 0)] == self.generation)
        n_held = int(held.sum())
        self.hits, self.misses = self.hits + n_held, self.misses + len(slots) - n_held
        if n_held == len(slots):
            return self._values[layer][torch.from_numpy(p)]
        fresh = compute(~held)
        if n_held == 0:
            return fresh
        out = torch.empty((len(slots), *fresh.shape[1:]), dtype=fresh.dtype, device=fresh.device)
        out[torch.from_numpy(~held)] = fresh
        out[torch.from_numpy(held)] = self._values[layer][torch.from_numpy(p[held])]
        return out

    # --- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        if not self.active:
            return {}
        n = min(self._written, self.window)
        return {"generation": self.generation, "written": self._written, "slot_at": self._slot_at[:n].copy(),
                "gen_at": self._gen_at[:n].copy(), "values": {k: v[:n].cpu() for k, v in self._values.items()}}

    def load_state_dict(self, state: dict) -> None:
        if not self.active or not state:  # a checkpoint from before the record: it fills again as the run acts
            return
        self.generation, self._written = int(state["generation"]), int(state["written"])
        n = len(state["slot_at"])
        self._slot_at[:n], self._gen_at[:n] = state["slot_at"], state["gen_at"]
        held = self._slot_at[:n] >= 0
        self._pos_of[self._slot_at[:n][held]] = np.flatnonzero(held)
        for layer, values in state["values"].items():
            self._values[layer] = torch.empty((self.window, *values.shape[1:]), dtype=values.dtype,
                                              device=self.device)
            self._values[layer][:n] = values.to(self.device)


class RemembersActing:
    """The criterion-facing methods (interface.CriterionView) of an agent that keeps an `ActingRecord` in
    `self.acting` beside its replay `self.replay`; the agent gives `_states(array)` (a drawn batch as the
    tensor its networks take) and `_outputs(net, states, layer)` (one network's raw output, no grad)."""

    def recent_states(self, batch_size: int, recent: int, rng: np.random.Generator) -> torch.Tensor:
        return self._states(self.replay.recent_states(batch_size, recent, rng))

    def recent_draw(self, batch_size: int, recent: int, rng: np.random.Generator) -> Draw:
        """`recent_states`' very draw, with the replay slots it came from."""
        slots = self.replay.recent_slots(batch_size, recent, rng)
        return Draw(self._states(self.replay.stacked(slots)), slots)

    def remember_acting(self, layer: str, window: int) -> None:
        """Keep the deployed network's outputs at `layer` for the last `window` states it acts on."""
        if layer not in LAYERS:
            raise ValueError(f"unknown layer {layer!r}; choose one of {LAYERS}")
        self.acting.remember(layer, window)

    def outputs(self, network: str, states: torch.Tensor | Draw, layer: str) -> torch.Tensor:
        """The raw output of `network` on states at `layer`. With a `Draw`, the deployed rows the acting
        record holds come from it, the rest from a forward pass."""
        net = pick_network(self, network)
        if isinstance(states, Draw):
            slots, states = states.slots, states.states
            if network == "deployed" and layer in self.acting.layers:
                return self.acting.outputs(slots, layer,
                                           lambda rows: self._outputs(net, states[torch.from_numpy(rows)], layer))
        return self._outputs(net, states, layer)
