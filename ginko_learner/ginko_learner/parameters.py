"""The learner's parameters and their defaults, written once.

:class:`LearnerParameters` holds what decides what the learner learns from a stream of
experiences: the paper's two repartitioning parameters (``repartitioning``: complete or
incremental; ``consistency``: active or passive checking) and its two boundary placements
(``boundary``), and our additions: ``passive_interval`` (when passive checking repartitions:
the paper leaves it open) and ``dead_band`` (how large a change still reads as constant; by
default found from the data, ``ginko_learner.noise_band``; a number >= 0 sets it). The
``initial_model`` is the paper's initial description of the robot's capabilities.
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
'initial_model']
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from numbers import Integral
from os import PathLike
from typing import Any, Mapping, Optional, Union

import numpy as np

from ginko_learner.errors import InvalidParameterError
from ginko_learner.noise_band import AUTO
from ginko_learner.pls import BOUNDARIES

__all__ = ['CONSISTENCIES', 'DEFAULTS', 'IGNORED', 'REPARTITIONINGS', 'LearnerParameters',
           'NodeSettings']

REPARTITIONINGS = ('complete', 'incremental')
CONSISTENCIES = ('active', 'passive')
IGNORED = ('sensor_names', 'use_sim_time', 'dead_band_found', 'noise_sigma_found')
"""Keys a learner's parameters may carry that decide nothing here: the sensor names that
/ginko/learner/parameters records beside the initial model, what an automatic dead band was
found to be (``dead_band_found``, ``noise_sigma_found``: the learner's report, recomputed when
the experiences are replayed) and ROS's own ``use_sim_time``."""


def _about(description: str, *, choices: tuple[str, ...] = (),
           integer: Optional[tuple[int, int]] = None,
           floating: Optional[tuple[float, float]] = None) -> dict[str, Any]:
    """A field's metadata: what the node's ParameterDescriptor says about it."""
    return {'description': description, 'choices': choices, 'integer_range': integer,
            'floating_point_range': floating}


@dataclass(frozen=True)
class LearnerParameters:
    """What decides what the learner learns; every field has its default here.

    Raises:
        InvalidParameterError: a value outside its documented values (the message names the
            parameter and the value).
    """

    repartitioning: str = field(default='incremental', metadata=_about(
        'complete (all of an action\'s space) or incremental (marked regions)',
        choices=REPARTITIONINGS))
    consistency: str = field(default='active', metadata=_about(
        'active (repartition at once) or passive (every passive_interval)',
        choices=CONSISTENCIES))
    boundary: str = field(default='conservative', metadata=_about(
        'PLS boundary placement: conservative or liberal', choices=BOUNDARIES))
    passive_interval: int = field(default=100, metadata=_about(
        'experiences between deferred repartitions in passive mode',
        integer=(1, 1_000_000)))
    dead_band: Union[float, tuple[float, ...]] = field(default=AUTO, metadata=_about(
        'largest change of a sensor that still reads as constant; -1: found from the data '
        '(each sensor\'s noise, after the first 200 experiences)', floating=(AUTO, 1e6)))
    initial_model: Union[str, Mapping[str, Any]] = field(default='', metadata=_about(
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

    def strategy(self) -> dict[str, Any]:
        """The strategy and dead band as plain values (what a run's report shows)."""
        band = self.dead_band
        return {'repartitioning': self.repartitioning, 'consistency': self.consistency,
                'boundary': self.boundary, 'passive_interval': self.passive_interval,
                'dead_band': list(band) if isinstance(band, tuple) else band}


@dataclass(frozen=True)
class NodeSettings:
    """The learner node's own settings: where it journals and how often it publishes."""

    run_dir: str = field(default='', metadata=_about(
        'run folder for the experience journal; empty: no persistence'))
    publish_period: float = field(default=0.1, metadata=_about(
        'seconds between status, model and marker updates', floating=(0.01, 60.0)))
    publish_markers: bool = field(default=True, metadata=_about(
        'publish region markers for RViz/Foxglove'))
    frame_id: str = field(default='world', metadata=_about('frame of the markers'))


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
