"""Experiences from the configuration stream: (configuration before, action, configuration after).

The simulator publishes every Configuration and, for every executed action, an ExecutedAction
naming the step it produced. Messages of two topics arrive in any order, so the builder pairs
them by (episode, step) and emits each experience once, in step order. The same builder turns a
recorded bag back into exactly the experiences the live learner saw.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from ginko_learner.errors import InvalidDataError


@dataclass(frozen=True)
class Experience:
    """One experience: the action executed at ``before`` produced ``after`` (step ``step``)."""

    episode: int
    step: int
    action: str
    before: tuple[float, ...]
    after: tuple[float, ...]


class ExperienceBuilder:
    """Pairs configurations and executed actions by (episode, step) into experiences.

    Args:
        window: how many unpaired configurations and actions to keep; older ones are dropped
            (counted in ``dropped``) so memory stays bounded when a topic stops.
    """

    def __init__(self, *, window: int = 4096) -> None:
        if window < 2:
            raise InvalidDataError(f'window must be at least 2, got {window}')
        self._window = window
        self._configs: dict[tuple[int, int], tuple[float, ...]] = {}
        self._actions: dict[tuple[int, int], str] = {}
        self.dropped = 0
        self.emitted = 0

    def add_configuration(self, episode: int, step: int,
                          values: Sequence[float]) -> list[Experience]:
        """Record a configuration; return the experiences it completes."""
        key = (int(episode), int(step))
        self._configs[key] = tuple(float(v) for v in values)
        out = []
        for k in (key, (key[0], key[1] + 1)):  # as the 'after' of k, or the 'before' of k+1
            exp = self._try(k)
            if exp is not None:
                out.append(exp)
        self._trim()
        return out

    def add_action(self, episode: int, step: int, action: str) -> list[Experience]:
        """Record that ``action`` produced configuration ``step``; return what it completes."""
        key = (int(episode), int(step))
        self._actions[key] = action
        exp = self._try(key)
        self._trim()
        return [] if exp is None else [exp]

    def _try(self, key: tuple[int, int]) -> Experience | None:
        episode, step = key
        prev = (episode, step - 1)
        if key in self._actions and key in self._configs and prev in self._configs:
            action = self._actions.pop(key)
            after = self._configs[key]
            before = self._configs.pop(prev)
            self.emitted += 1
            return Experience(episode, step, action, before, after)
        return None

    def _trim(self) -> None:
        for table in (self._configs, self._actions):
            while len(table) > self._window:
                table.pop(next(iter(table)))
                self.dropped += 1
