"""Learning a recorded stream again: from a journal or a bag, exactly as the live learner did.

Pure (no rclpy): `scripts/ginko relearn` uses it on a laptop with only Python.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

from ginko_learner.errors import GinkoError, InvalidParameterError
from ginko_learner.experience import Experience
from ginko_learner.initial_model import InitialModel, initial_model_from_dict, load_initial_model
from ginko_learner.journal import read_journal
from ginko_learner.memory import RegionMemory

STRATEGIES = {'repartitioning': ('complete', 'incremental'),
              'consistency': ('active', 'passive'),
              'boundary': ('conservative', 'liberal')}


def memory_from_parameters(params: Mapping[str, Any],
                           initial: InitialModel | None = None) -> RegionMemory:
    """A fresh memory from learner parameters (as /ginko/learner/parameters carries them).

    ``params['initial_model']`` is either a path to a YAML file or the model itself as a dict.
    """
    if initial is None:
        source = params.get('initial_model')
        if isinstance(source, Mapping):
            initial = initial_model_from_dict(source)
        elif isinstance(source, (str, Path)) and source:
            initial = load_initial_model(source)
        else:
            raise InvalidParameterError('learner parameters name no initial_model')
    return RegionMemory(
        initial.sensors, initial,
        repartitioning=params.get('repartitioning', 'incremental'),
        consistency=params.get('consistency', 'active'),
        boundary=params.get('boundary', 'conservative'),
        passive_interval=int(params.get('passive_interval', 100)),
        dead_band=params.get('dead_band', 1e-6))


def check_relearn(request: Mapping[str, str], memory: RegionMemory) -> None:
    """Raise a clear error for a relearn request that names an unknown strategy or action."""
    for key, allowed in STRATEGIES.items():
        value = request.get(key, '')
        if value and value not in allowed:
            raise InvalidParameterError(f'{key} must be one of {allowed} or empty, got {value!r}')
    action = request.get('action', '')
    if action and action not in memory.actions:
        raise InvalidParameterError(
            f'unknown action {action!r}; actions are {list(memory.actions)}')


def apply_relearn(memory: RegionMemory, request: Mapping[str, str]) -> int:
    """What /ginko/relearn does to a memory: switch strategies, repartition every region."""
    check_relearn(request, memory)
    memory.configure(repartitioning=request.get('repartitioning') or None,
                     consistency=request.get('consistency') or None,
                     boundary=request.get('boundary') or None)
    return memory.repartition(request.get('action') or None, all_regions=True)


def learn(memory: RegionMemory, entries: Iterable[Experience | dict]) -> tuple[int, int, int]:
    """Learn experiences and relearn requests in order; return (count, last step, episode)."""
    count = last_step = last_episode = 0
    for entry in entries:
        if isinstance(entry, dict):
            apply_relearn(memory, entry['relearn'])
            continue
        memory.observe(entry.before, entry.action, entry.after)
        count += 1
        last_step, last_episode = entry.step, entry.episode
    return count, last_step, last_episode


def replay_journal(memory: RegionMemory, path: Path | str) -> tuple[int, int, int]:
    """Learn a learner's journal again (a restart); see :func:`learn`."""
    return learn(memory, read_journal(path))


__all__ = ['GinkoError', 'apply_relearn', 'check_relearn', 'learn', 'memory_from_parameters',
           'replay_journal']
