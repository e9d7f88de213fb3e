"""A run learned again: every step's observation, the regions over time, partition snapshots.

:func:`replay` learns a run's entries (``ginko_lab.runs``) again in a fresh ``RegionMemory``
with the run's learner parameters (or others), which gives every step's ``Observation``
(misclassified? repartitioned?), the regions per action after every step and snapshots of the
partitions: the paper's figure sequence and later ones.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from ginko_lab.errors import LabError
from ginko_lab.runs import Run
from ginko_learner.errors import GinkoError
from ginko_learner.initial_model import initial_model_of
from ginko_learner.replay import apply_relearn, memory_from_parameters

__all__ = ['LATER_STEPS', 'SNAPSHOT_STEPS', 'Replay', 'Snapshot', 'replay']

SNAPSHOT_STEPS = (25, 50, 100, 200)
"""The paper's figure sequence: partitions after these many experiences."""
LATER_STEPS = (500, 1000, 5000)
"""Later snapshots, to show how the partition goes on (with the end of the run)."""


@dataclass(frozen=True)
class Snapshot:
    """An action's partition after ``step`` experiences, with its data (the paper's figure)."""

    step: int
    action: str
    regions: tuple[Any, ...]
    """CharacteristicRegion of the action, in tree order."""
    known_lower: Optional[tuple[float, ...]]
    known_upper: Optional[tuple[float, ...]]
    configs: np.ndarray
    """The action's data: configurations where it was executed (N, D)."""
    behaviours: np.ndarray
    """The behaviour observed at each of them (N, D)."""


@dataclass
class Replay:
    """A run learned again: per-step observations, region counts and partition snapshots."""

    observations: list[Any]
    region_counts: np.ndarray
    """(steps + 1, actions): regions of every action after k experiences."""
    actions: tuple[str, ...]
    snapshots: dict[int, dict[str, Snapshot]]
    """Partitions after each snapshot step and at the end (key: the step)."""
    memory: Any
    learn_seconds: float
    """Wall time of learning (observe and relearn calls only)."""
    initial_model: Any
    end_step: int = 0


def _snapshot(memory: Any, step: int, actions: Iterable[str]) -> dict[str, Snapshot]:
    out = {}
    for action in actions:
        configs, _, behaviours = memory.data(action)
        out[action] = Snapshot(step, action, tuple(memory.regions(action)), memory.known_lower,
                               memory.known_upper, configs, behaviours)
    return out


def replay(run: Run, *, snapshot_steps: Sequence[int] = SNAPSHOT_STEPS + LATER_STEPS,
           parameters: Optional[Mapping[str, Any]] = None) -> Replay:
    """Learn a run's entries again in a fresh memory (optionally with other parameters)."""
    params = dict(run.parameters if parameters is None else parameters)
    try:
        initial = initial_model_of(params.get('initial_model'))
        memory = memory_from_parameters(params, initial)
    except (GinkoError, TypeError, ValueError) as err:
        raise LabError(f'{run.folder}: unusable learner parameters ({err})') from err
    actions = memory.actions
    steps = sorted({int(s) for s in snapshot_steps if s > 0})
    n_exp = sum(1 for e in run.entries if not isinstance(e, dict))
    counts = np.empty((n_exp + 1, len(actions)), dtype=np.int32)
    counts[0] = [memory.n_regions(a) for a in actions]
    observations = []
    snapshots: dict[int, dict[str, Snapshot]] = {}
    learn = 0.0
    k = 0
    for entry in run.entries:
        if isinstance(entry, dict):
            t0 = time.perf_counter()
            try:
                apply_relearn(memory, entry['relearn'])
            except GinkoError:
                pass  # the live learner refused it too
            learn += time.perf_counter() - t0
            counts[k] = [memory.n_regions(a) for a in actions]
            continue
        t0 = time.perf_counter()
        try:
            obs = memory.observe(entry.before, entry.action, entry.after)
        except GinkoError:
            continue  # the live learner skipped it as well
        learn += time.perf_counter() - t0
        observations.append(obs)
        k += 1
        counts[k] = counts[k - 1] if not obs.repartitioned and not obs.misclassified else [
            memory.n_regions(a) for a in actions]
        if k in steps:
            snapshots[k] = _snapshot(memory, k, actions)
    counts = counts[:k + 1]
    snapshots[k] = _snapshot(memory, k, actions)
    return Replay(observations, counts, tuple(actions), snapshots, memory, learn, initial, k)
