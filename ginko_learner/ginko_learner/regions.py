"""Characteristic regions: boxes of configuration space where an action behaves uniformly."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

from ginko_learner.box import Box

Behaviour = tuple[int, ...]
"""A qualitative behaviour: the sign (-1, 0, +1) of the change of every sensor."""


@dataclass(frozen=True)
class CharacteristicRegion:
    """A region of one action, its behaviour and a summary of the sensor data seen in it.

    ``data_box`` is the bounding box of the region's data that show its behaviour (its
    support): where that behaviour was actually seen. PLS generalises a region to the whole box
    up to the next split (to infinity at the edge of the data), so the rest of ``box`` is a
    hypothesis; an optimistic planner trusts a non-nominal behaviour only near ``data_box``
    (``ginko_planner.oqb.optimistic_model``). None when no datum shows the behaviour.
    """

    action: str
    id: int
    box: Box
    behaviour: Behaviour
    data_count: int = 0
    support: int = 0
    marked_incorrect: bool = False
    change_mean: tuple[float, ...] = field(default=())
    change_std: tuple[float, ...] = field(default=())
    data_box: Box | None = None

    @property
    def purity(self) -> float:
        """Share of the region's data that show its behaviour (1 without data)."""
        return self.support / self.data_count if self.data_count else 1.0


Model = Mapping[str, Sequence[CharacteristicRegion]]
"""What the planner plans on: each action's characteristic regions."""
