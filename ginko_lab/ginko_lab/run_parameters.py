"""A run's learner parameters: recorded in its bag, named by its session, or given in a file.

The live learner latches its parameters and initial model on /ginko/learner/parameters and
publishes every relearn request with the number of experiences it followed on
/ginko/learner/relearns (:func:`parse_parameters`, :func:`parse_relearn`); a run folder's
``session.json`` names the params file every node started with and each node's overrides
(:func:`session_parameters`); ``scripts/ginko relearn --params FILE`` gives them as JSON or a
ROS params file (:func:`load_parameters`). The defaults are ``ginko_learner.parameters``'.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from ginko_lab.errors import LabError
from ginko_lab.topics import PARAMETERS_TOPIC, RELEARNS_TOPIC
from ginko_learner.errors import InvalidDataError, InvalidParameterError
from ginko_learner.initial_model import default_initial_model_path

__all__ = ['OVERRIDES', 'RelearnRequest', 'check_overrides', 'learner_section',
           'load_parameters', 'parse_parameters', 'parse_relearn', 'read_json',
           'run_folder_parameters', 'session_parameters', 'session_sections',
           'with_initial_model']

OVERRIDES = ('repartitioning', 'consistency', 'boundary', 'passive_interval', 'significance',
             't_alpha', 'split_ranking')
"""Learner parameters that relearning's ``overrides`` (and a profile, ``ginko_lab.profiles``)
may replace; a run's initial model and dead band (its world's noise) stay its own."""

_MAX_PARAMS_BYTES = 1 << 20


@dataclass(frozen=True)
class RelearnRequest:
    """A recorded relearn request: applied after ``experiences`` experiences were learned."""

    experiences: int
    request: Mapping[str, str]


def _reject_constant(name: str) -> None:
    raise ValueError(f'non-finite number {name}')


def parse_parameters(text: str) -> dict[str, Any]:
    """The learner parameters from the JSON of a /ginko/learner/parameters message."""
    try:
        params = json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as err:
        raise InvalidParameterError(f'{PARAMETERS_TOPIC}: not JSON ({err})') from err
    if not isinstance(params, dict):
        raise InvalidParameterError(f'{PARAMETERS_TOPIC}: expected a JSON object')
    return params


def parse_relearn(text: str) -> RelearnRequest:
    """A relearn request from the JSON of a /ginko/learner/relearns message."""
    try:
        d = json.loads(text, parse_constant=_reject_constant)
        count = d['experiences']
        request = d['relearn']
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ValueError('experiences must be an integer >= 0')
        if not isinstance(request, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in request.items()):
            raise ValueError('relearn must map strategy names to strings')
    except (ValueError, KeyError, TypeError, RecursionError) as err:
        raise InvalidDataError(f'{RELEARNS_TOPIC}: not a relearn record ({err})') from err
    return RelearnRequest(count, dict(request))


def check_overrides(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Validated strategy overrides (unset ones left out)."""
    out = {k: v for k, v in overrides.items() if v is not None and v != ''}
    unknown = sorted(set(out) - set(OVERRIDES))
    if unknown:
        raise InvalidParameterError(f'cannot override {unknown}; overridable: {list(OVERRIDES)}')
    if 'passive_interval' in out:
        value = out['passive_interval']
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidParameterError(
                f'passive_interval must be an integer >= 1, got {value!r}')
    return out


def read_json(path: Path) -> Optional[dict[str, Any]]:
    """A JSON object from a run folder's file; None when there is no such file."""
    try:
        data = json.loads(path.read_text(encoding='utf-8'))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        raise LabError(f'{path}: not readable JSON ({err})') from err
    if not isinstance(data, dict):
        raise LabError(f'{path}: expected a JSON object')
    return data


def learner_section(data: Any, source: str) -> dict[str, Any]:
    """The learner's parameters of a params document (ROS params-file form or flat)."""
    if not isinstance(data, dict):
        raise LabError(f'{source}: expected a mapping of learner parameters')
    if 'ginko_learner' in data:
        data = data['ginko_learner']
        if not isinstance(data, dict):
            raise LabError(f'{source}: ginko_learner must be a mapping')
    if 'ros__parameters' in data:
        data = data['ros__parameters']
        if not isinstance(data, dict):
            raise LabError(f'{source}: ros__parameters must be a mapping')
    return dict(data)


def with_initial_model(params: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``params`` naming an initial model: the shipped one when none is named, and a relative
    path taken from ``folder`` (the params file's) when the file is there."""
    model = params.get('initial_model')
    if not model:
        params['initial_model'] = str(default_initial_model_path())
    elif isinstance(model, str) and not Path(model).is_absolute() and (folder / model).is_file():
        params['initial_model'] = str(folder / model)
    return params


def load_parameters(path: Path) -> dict[str, Any]:
    """Learner parameters from a JSON or YAML file (data only: ``yaml.safe_load``)."""
    import yaml

    try:
        if path.stat().st_size > _MAX_PARAMS_BYTES:
            raise LabError(f'--params {path}: larger than {_MAX_PARAMS_BYTES} bytes')
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise LabError(f'--params {path}: no such file') from None
    except (OSError, UnicodeDecodeError) as err:
        raise LabError(f'--params {path}: cannot read: {err}') from err
    try:
        data = json.loads(text)  # as /ginko/learner/parameters carries them
    except ValueError:
        data = None
    try:
        data = yaml.safe_load(text) if data is None else data  # a ROS params file
    except yaml.YAMLError as err:
        raise LabError(f'--params {path}: neither JSON nor YAML: '
                       f'{" ".join(str(err).split())}') from err
    return with_initial_model(learner_section(data, f'--params {path}'), path.parent)


def session_parameters(session: Optional[Mapping[str, Any]]
                       ) -> tuple[dict[str, Any], dict[str, Any], Optional[Path]]:
    """The learner's and the simulator's parameters a session started with: its params file's
    sections, then its per-node overrides; and the params file read (None: no session, it
    names none, or it is unreadable, which counts as empty: the overrides still hold)."""
    (learner, sim), params_file = session_sections(session, ('ginko_learner', 'ginko_sim'))
    return learner, sim, params_file


def session_sections(session: Optional[Mapping[str, Any]], names: Sequence[str]
                     ) -> tuple[list[dict[str, Any]], Optional[Path]]:
    """The parameters of the nodes ``names`` a session started with (as
    :func:`session_parameters`), and the params file read."""
    import yaml

    sections: list[dict[str, Any]] = [{} for _ in names]
    if session is None:
        return sections, None
    params_file = Path(session['params']) if session.get('params') else None
    if params_file is not None:
        try:
            data = yaml.safe_load(params_file.read_text(encoding='utf-8')) or {}
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            data, params_file = {}, None
        if isinstance(data, dict):
            for name, target in zip(names, sections):
                section = data.get(name)
                if isinstance(section, dict) and isinstance(section.get('ros__parameters'),
                                                            dict):
                    target.update(section['ros__parameters'])
    nodes = session.get('nodes') or {}
    for name, target in zip(names, sections):
        overrides = (nodes.get(name) or {}).get('parameters') or {}
        if isinstance(overrides, dict):
            target.update(overrides)
    return sections, params_file


def run_folder_parameters(run_folder: Path) -> Optional[dict[str, Any]]:
    """The learner's parameters of a run folder (session.json: its params file and
    overrides), with its initial model; None when the session names no readable params."""
    try:
        session = read_json(run_folder / 'session.json')
    except LabError:
        return None
    learner, _, params_file = session_parameters(session)
    if params_file is None:
        return None
    return with_initial_model(learner, params_file.parent)
