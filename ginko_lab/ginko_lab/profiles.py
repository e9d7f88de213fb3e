"""Profiles: named params files for every node, shipped in ginko_commander's ``params/``.

``default`` (``params/default.yaml``) is GINKO with our additions; ``paper``
(``params/paper.yaml``) is the paper's system as written (``docs/paper-profile.md`` says every
choice the paper leaves open and which of our additions each default is). ``scripts/ginko run``,
``up``, ``relearn``, ``report`` and ``ablation`` take ``--profile NAME``; the offline lab reads a
profile's sections from here. Found without importing ginko_commander (whose package imports
rclpy): its installed share folder, else the source tree beside this package.

>>> sorted(PROFILES)
['default', 'paper']
>>> profile_name(profile_file('paper'))
'paper'
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Optional

from ginko_lab.errors import LabError

__all__ = ['PROFILES', 'apply_profile', 'learning_overrides', 'load_profile', 'profile_file',
           'profile_name', 'profile_section']

PROFILES = ('default', 'paper')
"""The shipped profiles."""

_SOURCE = Path(__file__).resolve().parents[2] / 'ginko_commander' / 'params'


def _folders() -> list[Path]:
    folders = []
    try:
        from ament_index_python.packages import get_package_share_directory
        folders.append(Path(get_package_share_directory('ginko_commander')) / 'params')
    except (ImportError, LookupError, ValueError, OSError):
        pass
    folders.append(_SOURCE)
    return folders


def profile_file(name: str) -> Path:
    """The params file of a shipped profile.

    Raises:
        LabError: an unknown profile (the message names the shipped ones), or its file missing.
    """
    if name not in PROFILES:
        raise LabError(f'unknown profile {name!r}; expected one of {list(PROFILES)}')
    for folder in _folders():
        path = folder / f'{name}.yaml'
        if path.is_file():
            return path
    raise LabError(f'profile {name!r}: {name}.yaml is in none of {[str(f) for f in _folders()]}')


def profile_name(params_file: Optional[Path | str]) -> str:
    """The profile a params file is ('default' for None, 'custom' for a file of one's own)."""
    if params_file is None:
        return 'default'
    path = Path(params_file).resolve()
    for name in PROFILES:
        try:
            if profile_file(name).resolve() == path:
                return name
        except LabError:
            continue
    return 'custom'


def load_profile(name: str) -> dict[str, dict[str, Any]]:
    """A profile's parameters: node name to its ``ros__parameters``."""
    import yaml
    path = profile_file(name)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as err:
        raise LabError(f'profile {name!r} ({path}): not readable YAML: '
                       f'{" ".join(str(err).split())}') from err
    return {node: dict((section or {}).get('ros__parameters') or {})
            for node, section in data.items() if isinstance(section, Mapping)}


def profile_section(name: str, node: str) -> dict[str, Any]:
    """One node's parameters in a profile (empty when the profile sets none)."""
    return dict(load_profile(name).get(node, {}))


def learning_overrides(name: str) -> dict[str, Any]:
    """What profile ``name`` decides of a recorded run's learning (the keys relearning may
    override, ``ginko_lab.run_parameters.OVERRIDES``)."""
    from ginko_lab.run_parameters import OVERRIDES
    learner = profile_section(name, 'ginko_learner')
    return {k: v for k, v in learner.items() if k in OVERRIDES}


def apply_profile(run: Any, name: str) -> None:
    """Learn and plan a run (``ginko_lab.runs.Run``) as profile ``name`` would have: its
    learning (:func:`learning_overrides`) and planner section replace the run's."""
    profile = load_profile(name)
    run.parameters = {**run.parameters, **learning_overrides(name)}
    run.planner = dict(profile.get('ginko_planner', {}))
    run.profile = name
