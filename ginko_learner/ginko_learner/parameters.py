"""The learner's parameters and their defaults, written once.

:class:`LearnerParameters` holds what decides what the learner learns from a stream of
experiences: the paper's two repartitioning parameters (``repartitioning``: complete or
incremental; ``consistency``: active or passive checking) and its two boundary placements
(``boundary``), and our additions: ``passive_interval`` (when passive checking repartitions:
the paper leaves it open), ``dead_band`` (how large a change still reads as constant; by
default found from the data, ``ginko_learner.noise_band``; a number >= 0 sets it) and
``max_abs_value`` and ``max_change`` (what is no plausible reading:
``ginko_learner.plausibility``). PLS's confidence factor and ranking: ``significance``
(``bonferroni``, ours: ``t_alpha`` corrected for the node's comparisons; ``fixed``: the paper's
fixed ``t_alpha``) and ``split_ranking`` (``null_error``, ours; ``dissimilarity``: the paper's
``d``). The ``initial_model`` is the paper's initial description of the robot's capabilities.
:class:`NodeSettings` holds the learner node's own settings (journal, publishing).

Everything that needs a default reads it here: ``RegionMemory``'s keyword defaults, the learner
node's declared ROS parameters (names, defaults, descriptions, ranges), a recorded run's
parameters (``ginko_lab``), and a test holds ``ginko_commander/params/default.yaml`` to them.

>>> LearnerParameters.from_mapping({'boundary': 'liberal', 'passive_interval': 40}).boundary
'liberal'
>>> LearnerParameters.from_mapping({'boundry': 'liberal'})
Traceback (most recent call last):
    ...
ginko_learner.errors.InvalidParameterError: unknown learner parameter 'boundry' (= 'liberal'); \
expected one of ['repartitioning', 'consistency', 'boundary', 'passive_interval', 'dead_band', \
'significance', 't_alpha', 'split_ranking', 'max_abs_value', 'max_change', 'initial_model']
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from numbers import Integral
from os import PathLike
from typing import Any, Mapping, Optional, Union

import numpy as np

from ginko_learner.errors import InvalidParameterError
from ginko_learner.noise_band import AUTO
from ginko_learner.plausibility import Limits
from ginko_learner.pls import BOUNDARIES, RANKINGS

__all__ = ['CONSISTENCIES', 'DEFAULTS', 'IGNORED', 'REPARTITIONINGS', 'SIGNIFICANCES',
           'LearnerParameters', 'NodeSettings', 'parameter_about']

REPARTITIONINGS = ('complete', 'incremental')
CONSISTENCIES = ('active', 'passive')
SIGNIFICANCES = ('bonferroni', 'fixed')
EXECUTORS = ('ginko_sim', 'ginko_adapter', 'ginko_replay')
"""The nodes that execute steps (the simulator, a robot's adapter) or replay recorded ones."""
IGNORED = ('sensor_names', 'use_sim_time', 'dead_band_found', 'noise_sigma_found')
"""Keys a learner's parameters may carry that decide nothing here: the sensor names that
/ginko/learner/parameters records beside the initial model, what an automatic dead band was
found to be (``dead_band_found``, ``noise_sigma_found``: the learner's report, recomputed when
the experiences are replayed) and ROS's own ``use_sim_time``."""


def parameter_about(description: str, *, choices: tuple[str, ...] = (),
           integer: Optional[tuple[int, int]] = None,
           floating: Optional[tuple[float, float]] = None) -> dict[str, Any]:
    """A field's metadata: what the node's ParameterDescriptor says about it (every parameter
    table's: ``ginko_planner.parameters`` too)."""
    return {'description': description, 'choices': choices, 'integer_range': integer,
            'floating_point_range': floating}


@dataclass(frozen=True)
class LearnerParameters:
    """What decides what the learner learns; every field has its default here.

    Raises:
        InvalidParameterError: a value outside its documented values (the message names the
            parameter and the value).
    """

    repartitioning: str = field(default='incremental', metadata=parameter_about(
        'complete (all of an action\'s space) or incremental (marked regions)',
        choices=REPARTITIONINGS))
    consistency: str = field(default='active', metadata=parameter_about(
        'active (repartition at once) or passive (every passive_interval)',
        choices=CONSISTENCIES))
    boundary: str = field(default='conservative', metadata=parameter_about(
        'PLS boundary placement: conservative or liberal', choices=BOUNDARIES))
    passive_interval: int = field(default=100, metadata=parameter_about(
        'experiences between deferred repartitions in passive mode',
        integer=(1, 1_000_000)))
    dead_band: Union[float, tuple[float, ...]] = field(default=AUTO, metadata=parameter_about(
        'largest change of a sensor that still reads as constant; -1: found from the data '
        '(each sensor\'s noise, after the first 200 experiences)', floating=(AUTO, 1e6)))
    significance: str = field(default='bonferroni', metadata=parameter_about(
        'PLS confidence factor: bonferroni (ours: corrected for a node\'s comparisons at '
        'alpha 0.05) or fixed (the paper: t_alpha as given)', choices=SIGNIFICANCES))
    t_alpha: float = field(default=1.0, metadata=parameter_about(
        'the fixed PLS confidence factor (significance fixed)', floating=(0.0, 100.0)))
    split_ranking: str = field(default='null_error', metadata=parameter_about(
        'how PLS ranks significant splits: null_error (ours) or dissimilarity (the paper\'s d)',
        choices=RANKINGS))
    max_abs_value: float = field(default=1e6, metadata=parameter_about(
        'largest magnitude of a plausible sensor value; experiences beyond it are refused',
        floating=(1e-6, 1e300)))
    max_change: float = field(default=1e4, metadata=parameter_about(
        'largest plausible change of one sensor in one step; larger ones are refused',
        floating=(1e-6, 1e300)))
    initial_model: Union[str, Mapping[str, Any]] = field(default='', metadata=parameter_about(
        'YAML file of the deliberately inadequate initial model (empty: the shipped '
        'config/initial_model.yaml); offline also the model itself, as recorded'))

    def __post_init__(self) -> None:
        for f in fields(self):
            about = f.metadata
            value = getattr(self, f.name)
            if about['choices'] and value not in about['choices']:
                raise InvalidParameterError(
                    f'{f.name} must be one of {about["choices"]}; got {value!r}')
        interval = self.passive_interval
        if isinstance(interval, bool) or not isinstance(interval, Integral) or interval < 1:
            raise InvalidParameterError(
                f'passive_interval must be an integer >= 1; got {interval!r}')
        object.__setattr__(self, 'passive_interval', int(interval))
        object.__setattr__(self, 'dead_band', _dead_band(self.dead_band))
        t = self.t_alpha
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not 0.0 <= t <= 100.0:
            raise InvalidParameterError(f't_alpha must be a number in [0, 100]; got {t!r}')
        object.__setattr__(self, 't_alpha', float(t))
        limits = Limits(self.max_abs_value, self.max_change)  # raises for a bad one
        object.__setattr__(self, 'max_abs_value', limits.max_abs_value)
        object.__setattr__(self, 'max_change', limits.max_change)
        if isinstance(self.initial_model, PathLike):
            object.__setattr__(self, 'initial_model', str(self.initial_model))
        if not isinstance(self.initial_model, (str, Mapping)):
            raise InvalidParameterError(
                f'initial_model must be a path or a model; got {self.initial_model!r}')

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> LearnerParameters:
        """Parameters from a mapping (a params file's section, /ginko/learner/parameters).

        Missing keys take their defaults; the node's settings (:class:`NodeSettings`) and
        :data:`IGNORED` keys are passed over; any other key is an error naming it.
        """
        own = [f.name for f in fields(cls)]
        passed = {f.name for f in fields(NodeSettings)} | set(IGNORED)
        chosen = {}
        for key, value in values.items():
            if key in own:
                chosen[key] = value
            elif key not in passed:
                raise InvalidParameterError(
                    f'unknown learner parameter {key!r} (= {value!r}); expected one of {own}')
        if isinstance(chosen.get('passive_interval'), float) and \
                float(chosen['passive_interval']).is_integer():
            chosen['passive_interval'] = int(chosen['passive_interval'])  # 100.0 from YAML
        return cls(**chosen)

    def limits(self) -> Limits:
        """What a plausible reading is (``ginko_learner.plausibility``)."""
        return Limits(self.max_abs_value, self.max_change)

    def strategy(self) -> dict[str, Any]:
        """The strategy and dead band as plain values (what a run's report shows)."""
        band = self.dead_band
        return {'repartitioning': self.repartitioning, 'consistency': self.consistency,
                'boundary': self.boundary, 'passive_interval': self.passive_interval,
                'dead_band': list(band) if isinstance(band, tuple) else band,
                'significance': self.significance, 't_alpha': self.t_alpha,
                'split_ranking': self.split_ranking}

    def memory_options(self) -> dict[str, Any]:
        """``RegionMemory``'s keywords for PLS: the fixed ``t_alpha`` (None: corrected) and the
        ranking."""
        return {'t_alpha': self.t_alpha if self.significance == 'fixed' else None,
                'split_ranking': self.split_ranking}


@dataclass(frozen=True)
class NodeSettings:
    """The learner node's own settings: where it journals and how often it publishes."""

    run_dir: str = field(default='', metadata=parameter_about(
        'run folder for the experience journal; empty: no persistence'))
    publish_period: float = field(default=0.1, metadata=parameter_about(
        'seconds between status, model and marker updates', floating=(0.01, 60.0)))
    publish_markers: bool = field(default=True, metadata=parameter_about(
        'publish region markers for RViz/Foxglove'))
    frame_id: str = field(default='world', metadata=parameter_about('frame of the markers'))
    executors: tuple[str, ...] = field(default=EXECUTORS, metadata=parameter_about(
        'names of the nodes whose /ginko/configuration and /ginko/executed_action are learned '
        '(each with one publisher per stream); while any other node publishes on them, no '
        'experience is learned (ginko_learner/README.md)'))


def _dead_band(value: Any) -> Union[float, tuple[float, ...]]:
    """One number, or one per sensor, as floats; a negative one (``AUTO``) is found from data."""
    try:
        band = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        band = None
    if isinstance(value, bool) or band is None or band.ndim > 1 or np.isnan(band).any():
        raise InvalidParameterError(
            f'dead_band must be a number >= 0 (or < 0: found from the data) or a sequence of '
            f'them; got {value!r}')
    band = np.where(band < 0, AUTO, band)
    return float(band) if band.ndim == 0 else tuple(band.tolist())


DEFAULTS = LearnerParameters()
"""The defaults, for whoever needs one of them (``RegionMemory``'s keywords)."""
