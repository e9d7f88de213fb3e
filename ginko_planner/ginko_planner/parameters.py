"""The navigation loop's choices and their defaults, written once: the paper's and ours.

:class:`NavigationParameters` holds what decides how ``Navigator`` plans, executes and explores
beyond the plan search's own limits; the planner node declares each field as a ROS parameter
(its description from here), the offline lab builds its ``Navigator`` from the same table, and
the profiles (``ginko_commander/params/*.yaml``) set them. The defaults are ours; the ``paper``
profile turns each addition off (``docs/paper-profile.md``).

>>> NavigationParameters.from_mapping({'oqb': 'paper', 'probe_share': 0}).navigator_options()
{'oqb': 'paper', 'optimistic': True, 'clearance': 0.0, 'probe_share': 0.0, 'novelty': 1.0, \
'follow_obstacles': True, 'max_hold': 15}
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from ginko_learner.errors import InvalidParameterError
from ginko_learner.parameters import parameter_about
from ginko_planner.oqb import OQB_MODES

__all__ = ['NavigationParameters']


@dataclass(frozen=True)
class NavigationParameters:
    """How the navigation loop plans and explores; every field has its default here.

    Raises:
        InvalidParameterError: a value outside its documented values.
    """

    oqb: str = field(default='sweep', metadata=parameter_about(
        'reading of OQBs: sweep (ours: the goal\'s extension swept back to the first '
        'obstruction), contact or paper (the region intersected with the goal\'s extension)',
        choices=OQB_MODES))
    optimistic: bool = field(default=True, metadata=parameter_about(
        'when the model has no plan, plan where it has no evidence with the actions\' nominal '
        'behaviours (ours); false: plan on the model only, as the paper does'))
    clearance: bool = field(default=False, metadata=parameter_about(
        'navigation plans keep a few action steps from the sides of obstructions they pass '
        '(ours); false: the paper\'s OQBs'))
    probe_share: float = field(default=0.5, metadata=parameter_about(
        'share of exploration holds probing actions that move toward the goal (ours); 0: the '
        'paper\'s random wander', floating=(0.0, 1.0)))
    novelty: float = field(default=1.0, metadata=parameter_about(
        'exploration\'s bias toward actions not chosen lately (ours); 0: uniform, as the paper',
        floating=(0.0, 100.0)))
    follow_obstacles: bool = field(default=True, metadata=parameter_about(
        'after a stalled plan step, slide along what blocked it trying the action (ours); '
        'false: replan at once'))
    max_hold: int = field(default=15, metadata=parameter_about(
        'longest hold of an exploration action, steps', integer=(1, 10_000)))

    def __post_init__(self) -> None:
        if self.oqb not in OQB_MODES:
            raise InvalidParameterError(f'oqb must be one of {OQB_MODES}; got {self.oqb!r}')
        for name in ('optimistic', 'clearance', 'follow_obstacles'):
            if not isinstance(getattr(self, name), bool):
                raise InvalidParameterError(
                    f'{name} must be true or false; got {getattr(self, name)!r}')
        for name, (lo, hi) in (('probe_share', (0.0, 1.0)), ('novelty', (0.0, 100.0))):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not lo <= value <= hi:
                raise InvalidParameterError(f'{name} must be a number in [{lo}, {hi}]; '
                                            f'got {value!r}')
            object.__setattr__(self, name, float(value))
        if isinstance(self.max_hold, bool) or not isinstance(self.max_hold, int) or \
                self.max_hold < 1:
            raise InvalidParameterError(f'max_hold must be an integer >= 1; got '
                                        f'{self.max_hold!r}')

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> NavigationParameters:
        """The fields a mapping (a profile's planner section) sets; other keys are passed over
        (the planner node's own: cost, max_depth, limits)."""
        own = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in own})

    def navigator_options(self) -> dict[str, Any]:
        """``Navigator``'s keywords (``clearance`` None: a few action steps, ``plan``'s)."""
        return {'oqb': self.oqb, 'optimistic': self.optimistic,
                'clearance': None if self.clearance else 0.0,
                'probe_share': self.probe_share, 'novelty': self.novelty,
                'follow_obstacles': self.follow_obstacles, 'max_hold': self.max_hold}
