"""The deliberately inadequate initial model: one all-space region per action.

The paper hands GINKO "an inadequate initial characterization of the effects of the robot's
actions": it is not told that obstacles stop it. Each action starts with a single characteristic
region covering all of configuration space with the action's nominal behaviour, and learning
must find the rest. The model is read from YAML (``yaml.safe_load``, so a file can never run
code)::

    sensors: [x, y]
    actions:
      move_right: {x: 1}     # nominal behaviour; unnamed sensors are 0 (constant)
      move_left: {x: -1}

>>> m = initial_model_from_dict({'sensors': ['x', 'y'], 'actions': {'move_up': {'y': 1}}})
>>> m.nominal('move_up')
(0, 1)
>>> m.regions()['move_up'][0].box == Box.everything(2)
True
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Union

import yaml

from ginko_learner.box import Box
from ginko_learner.errors import ModelFileError, UnknownActionError
from ginko_learner.regions import Behaviour, CharacteristicRegion

_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_MAX_FILE_BYTES = 1 << 20


@dataclass(frozen=True)
class InitialModel:
    """Sensor names and, per action, its nominal behaviour (the sign of each sensor's change)."""

    sensors: tuple[str, ...]
    actions: tuple[str, ...]
    behaviours: tuple[Behaviour, ...]
    """Nominal behaviour of each action, in the order of :attr:`actions`."""

    def __post_init__(self) -> None:
        sensors = tuple(self.sensors)
        actions = tuple(self.actions)
        behaviours = tuple(tuple(b) for b in self.behaviours)
        _check_names(sensors, 'sensors')
        _check_names(actions, 'actions')
        if len(actions) != len(behaviours):
            raise ModelFileError(f'{len(actions)} actions but {len(behaviours)} behaviours')
        for name, b in zip(actions, behaviours):
            if len(b) != len(sensors):
                raise ModelFileError(
                    f'actions.{name}: behaviour has {len(b)} entries for {len(sensors)} sensors')
            for sensor, v in zip(sensors, b):
                if isinstance(v, bool) or not isinstance(v, int) or v not in (-1, 0, 1):
                    raise ModelFileError(
                        f'actions.{name}.{sensor}: expected -1, 0 or 1; got {v!r}')
        object.__setattr__(self, 'sensors', sensors)
        object.__setattr__(self, 'actions', actions)
        object.__setattr__(self, 'behaviours', behaviours)

    def nominal(self, action: str) -> Behaviour:
        """The nominal behaviour of ``action``; UnknownActionError if the model lacks it."""
        try:
            return self.behaviours[self.actions.index(action)]
        except ValueError as err:
            raise UnknownActionError(
                f'unknown action {action!r}; the initial model has {list(self.actions)}') from err

    def as_dict(self) -> dict[str, Any]:
        """The YAML structure (only non-zero entries per action)."""
        return {'sensors': list(self.sensors),
                'actions': {a: {s: v for s, v in zip(self.sensors, b) if v}
                            for a, b in zip(self.actions, self.behaviours)}}

    def regions(self) -> dict[str, list[CharacteristicRegion]]:
        """The model as the planner sees it: one all-space region per action (ids 0, 1, ...)."""
        return {a: [CharacteristicRegion(a, i, Box.everything(len(self.sensors)), b)]
                for i, (a, b) in enumerate(zip(self.actions, self.behaviours))}


def _check_name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise ModelFileError(
            f'{where}: expected a name of letters, digits and underscores; got {value!r}')
    return value


def _check_names(names: tuple[Any, ...], key: str) -> None:
    if not names:
        raise ModelFileError(f'{key!r} must name at least one entry')
    for i, name in enumerate(names):
        _check_name(name, f'{key}[{i}]')
    if len(set(names)) != len(names):
        dup = next(s for s in names if names.count(s) > 1)
        raise ModelFileError(f'{key!r} names {dup!r} twice')


def initial_model_from_dict(d: Mapping[str, Any]) -> InitialModel:
    """Validate the YAML structure and build the model; errors name the bad key.

    Raises:
        ModelFileError: a missing, unknown or malformed key.
    """
    if not isinstance(d, Mapping):
        raise ModelFileError(
            'initial model must be a mapping with keys sensors and actions; '
            f'got {type(d).__name__}')
    unknown = sorted(str(k) for k in d if k not in ('sensors', 'actions'))
    if unknown:
        raise ModelFileError(
            f'unknown key {unknown[0]!r} in initial model; expected only sensors and actions')
    for key in ('sensors', 'actions'):
        if key not in d:
            raise ModelFileError(f'initial model is missing the key {key!r}')
    sensors = d['sensors']
    if not isinstance(sensors, (list, tuple)) or not sensors:
        raise ModelFileError(f"'sensors' must be a non-empty list of names; got {sensors!r}")
    names = tuple(sensors)
    _check_names(names, 'sensors')
    actions = d['actions']
    if not isinstance(actions, Mapping) or not actions:
        raise ModelFileError(f"'actions' must be a non-empty mapping; got {actions!r}")
    action_names = []
    behaviours = []
    for name, spec in actions.items():
        _check_name(name, 'actions')
        where = f'actions.{name}'
        if spec is None:
            spec = {}
        if not isinstance(spec, Mapping):
            raise ModelFileError(
                f'{where}: expected a mapping of sensor to -1, 0 or 1; got {spec!r}')
        behaviour = [0] * len(names)
        for sensor, value in spec.items():
            if sensor not in names:
                raise ModelFileError(
                    f'{where}.{sensor}: unknown sensor; the sensors are {list(names)}')
            if isinstance(value, bool) or not isinstance(value, int) or value not in (-1, 0, 1):
                raise ModelFileError(f'{where}.{sensor}: expected -1, 0 or 1; got {value!r}')
            behaviour[names.index(sensor)] = value
        action_names.append(name)
        behaviours.append(tuple(behaviour))
    return InitialModel(names, tuple(action_names), tuple(behaviours))


def load_initial_model(path: Union[str, Path]) -> InitialModel:
    """Read an initial model from a YAML file.

    Raises:
        ModelFileError: the file is missing, too large, not YAML or not a valid model.
    """
    p = Path(path)
    try:
        if p.stat().st_size > _MAX_FILE_BYTES:
            raise ModelFileError(f'{p}: initial model file larger than {_MAX_FILE_BYTES} bytes')
        text = p.read_text(encoding='utf-8')
    except OSError as err:
        raise ModelFileError(f'{p}: cannot read initial model: {err}') from err
    except UnicodeDecodeError as err:
        raise ModelFileError(f'{p}: initial model is not UTF-8 text') from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:  # on one line: CLIs print it as their one-line error
        raise ModelFileError(f'{p}: not valid YAML: {" ".join(str(err).split())}') from err
    try:
        return initial_model_from_dict(data)
    except ModelFileError as err:
        raise ModelFileError(f'{p}: {err}') from err


def default_initial_model_path() -> Path:
    """The initial model shipped with ginko_learner: the installed share folder's (where
    ``ros2 run`` finds it), else the source tree's (a checkout without a build)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        shared = Path(get_package_share_directory('ginko_learner')) / 'config'
        if (shared / 'initial_model.yaml').is_file():
            return shared / 'initial_model.yaml'
    except (ImportError, LookupError, ValueError):
        pass
    return Path(__file__).resolve().parents[1] / 'config' / 'initial_model.yaml'


def initial_model_path_for_world(world: str) -> Path:
    """The shipped initial model for a shipped world: ``config/initial_model_<world>.yaml``
    where there is one (``ranges``, ``diffdrive``), else the default world's (``default`` and
    ``noisy`` share its two position sensors and four moves, and a world file names none)."""
    shipped = default_initial_model_path()
    name = str(world)
    if not name.isidentifier():  # a path to a world file: its initial model is the user's
        return shipped
    own = shipped.with_name(f'initial_model_{name}.yaml')
    return own if own.is_file() else shipped


def initial_model_of(source: Union[str, Path, Mapping[str, Any], None]) -> InitialModel:
    """The initial model a learner parameter names: a YAML path, the model itself as a mapping
    (as /ginko/learner/parameters records it), or empty for the shipped one.

    Raises:
        ModelFileError: an unreadable file or a malformed model.
    """
    if isinstance(source, Mapping):
        return initial_model_from_dict(source)
    return load_initial_model(source or default_initial_model_path())
