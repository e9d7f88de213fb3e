"""Learning a recorded stream again: from a journal or a bag, exactly as the live learner did.

Pure (no rclpy): `scripts/ginko relearn` uses it on a laptop with only Python.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

from ginko_learner.errors import GinkoError, InvalidParameterError
from ginko_learner.experience import Experience
from ginko_learner.initial_model import InitialModel, initial_model_of
from ginko_learner.journal import read_journal
from ginko_learner.memory import RegionMemory
from ginko_learner.parameters import CONSISTENCIES, REPARTITIONINGS, LearnerParameters
from ginko_learner.pls import BOUNDARIES

STRATEGIES = {'repartitioning': REPARTITIONINGS, 'consistency': CONSISTENCIES,
              'boundary': BOUNDARIES}


def memory_from_parameters(params: Mapping[str, Any] | LearnerParameters,
                           initial: InitialModel | None = None) -> RegionMemory:
    """A fresh memory from learner parameters (as /ginko/learner/parameters carries them).

    ``params['initial_model']`` is either a path to a YAML file or the model itself as a dict;
    it must be named unless ``initial`` is given (a recorded stream says which model it
    learned from).
    """
    if not isinstance(params, LearnerParameters):
        params = LearnerParameters.from_mapping(params)
    if initial is None:
        if not params.initial_model:
            raise InvalidParameterError('learner parameters name no initial_model')
        initial = initial_model_of(params.initial_model)
    return RegionMemory(
        initial.sensors, initial, repartitioning=params.repartitioning,
        consistency=params.consistency, boundary=params.boundary,
        passive_interval=params.passive_interval, dead_band=params.dead_band,
        **params.memory_options())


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
