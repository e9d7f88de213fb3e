"""Runs: a run folder or a bag, read once into experiences and the parameters to learn them.

A run folder (``scripts/ginko run`` or ``up``) holds the learner's journal
(``memory/experiences.jsonl``), ``session.json`` (domain, params file, per-node overrides), often
a bag (``bag/``) and ``summary.json``. :func:`load_run` reads the experiences of a run folder
from its journal (or, without one, from its bag) and those of a bag named explicitly from the
bag (configurations and executed actions paired as the learner pairs them:
``ginko_lab.experiences``, with the recorded relearn requests in place), and the learner's
parameters: the bag's latched ``/ginko/learner/parameters``, else the params file and overrides
of ``session.json``, else the defaults (``ginko_learner.parameters``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from ginko_lab.bag_columns import OpenBag, TopicColumn, decode_message, open_bag, read_topics
from ginko_lab.errors import LabError
from ginko_lab.experiences import stream_experiences
from ginko_lab.profiles import profile_name
from ginko_lab.run_parameters import parse_parameters, parse_relearn, read_json, session_sections
from ginko_lab.topics import (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, PARAMETERS_TOPIC,
                              RELEARNS_TOPIC)
from ginko_learner.initial_model import default_initial_model_path
from ginko_learner.parameters import DEFAULTS

__all__ = ['JOURNAL', 'RUN_BAG', 'Run', 'bag_entries', 'gap_note', 'load_run', 'resolve_bag']

JOURNAL = Path('memory') / 'experiences.jsonl'
RUN_BAG = 'bag'
"""The bag folder inside a run folder (GinkoSession records to ``<run>/bag``)."""


@dataclass
class Run:
    """A run folder's experiences and what is needed to learn them again."""

    folder: Path
    """Where the run's files are (and where its report goes)."""
    entries: list[Any]
    """Experiences and ``{'relearn': {...}}`` requests, in stream order."""
    parameters: dict[str, Any]
    """Learner parameters (``initial_model`` as a dict or a path)."""
    parameters_source: str
    """``'bag'``, ``'session'`` or ``'defaults'``."""
    source: str
    """``'journal'`` or ``'bag'``: where the experiences came from."""
    world: str = 'default'
    sim_seed: int = 0
    seed: Optional[int] = None
    """The wander's seed (summary.json), else the simulator's."""
    summary: Optional[dict[str, Any]] = None
    wander_steps: Optional[int] = None
    """Experiences of the wander (summary.json ``steps``); the rest came from navigation."""
    offline: bool = False
    """Made in-process by ``ginko_lab.offline`` (pure simulator, no ROS graph)."""
    notes: list[str] = field(default_factory=list)
    """What the reader of a report should know about how the run was read."""
    profile: str = 'default'
    """The profile the run was made with (``ginko_lab.profiles``; 'custom': a file of one's
    own)."""
    planner: dict[str, Any] = field(default_factory=dict)
    """The planner's parameters it started with (its navigation choices:
    ``ginko_planner.parameters``)."""

    @property
    def label(self) -> str:
        """A short name: the folder and the seed."""
        return f'{self.folder.name} (seed {self.seed})'


def resolve_bag(path: Path) -> tuple[Path, Optional[Path]]:
    """The bag a PATH names, and the run folder it belongs to (None if it is not in one).

    A folder that holds neither ``.mcap`` files nor ``metadata.yaml`` but a ``bag/`` folder is a
    run folder; anything else is handed to ginko_bag, which says what is wrong with it.
    """
    if not path.exists():
        raise LabError(f'{path} does not exist: expected a bag folder, an .mcap file or a '
                       f'run folder holding {RUN_BAG}/')
    if path.is_dir():
        is_bag = (path / 'metadata.yaml').exists() or any(path.glob('*.mcap'))
        if not is_bag and (path / RUN_BAG).is_dir():
            return path / RUN_BAG, path
        parent = path.parent
        return path, parent if (parent / 'session.json').is_file() else None
    folder = path.parent
    if (folder.parent / 'session.json').is_file() and folder.name == RUN_BAG:
        return path, folder.parent
    return path, None


def _is_bag(path: Path) -> bool:
    return (path.is_file() and path.suffix == '.mcap') or (
        path.is_dir() and (path / 'metadata.yaml').is_file()) or (
        path.is_dir() and any(path.glob('*.mcap')) and not (path / JOURNAL).exists())


def _bag_parameters(bag: OpenBag, notes: list[str]) -> Optional[dict[str, Any]]:
    """The learner's recorded parameters (the first: its start), or None."""
    try:
        columns, _ = read_topics(bag, [PARAMETERS_TOPIC])
        recorded = columns.get(PARAMETERS_TOPIC, TopicColumn.empty()).in_stream_order()
        if recorded:
            return parse_parameters(decode_message(PARAMETERS_TOPIC, recorded[0]).data)
    except Exception as err:  # noqa: BLE001 - any unreadable bag: fall back to the session
        notes.append(f'cannot read parameters from {bag.path} ({err}); using session.json')
    return None


def bag_entries(bag: OpenBag, sensor_names: Optional[Sequence[str]] = None) -> list[Any]:
    """The experiences of a bag as the learner built them (with relearn requests in place).

    A relearn request recorded after ``n`` experiences comes before the ``n``-th; those
    recorded after more experiences than the bag holds come at the end.
    """
    topics = [CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, RELEARNS_TOPIC]
    decode = bag.decoder(topics)
    columns, _ = read_topics(bag, topics)
    experiences = stream_experiences(
        columns.get(CONFIGURATION_TOPIC, TopicColumn.empty()),
        columns.get(EXECUTED_ACTION_TOPIC, TopicColumn.empty()), sensor_names,
        decode=decode).experiences()
    relearns = [parse_relearn(decode_message(RELEARNS_TOPIC, m, decode).data) for m in
                columns.get(RELEARNS_TOPIC, TopicColumn.empty()).in_stream_order()]
    entries: list[Any] = []
    pending = sorted(relearns, key=lambda r: r.experiences)
    for i, exp in enumerate(experiences):
        while pending and pending[0].experiences <= i:
            entries.append({'relearn': dict(pending.pop(0).request)})
        entries.append(exp)
    entries.extend({'relearn': dict(r.request)} for r in pending)
    return entries


def gap_note(entries: Sequence[Any], what: str) -> str:
    """'<what> has gaps: ...' when the experiences' step numbers skip steps, else ''."""
    from ginko_ros.streams import StepGaps

    gaps = StepGaps()
    for entry in entries:
        if not isinstance(entry, dict):
            gaps.see(entry.step)
    if not gaps.unseen:
        return ''
    return f'{what} has gaps: {gaps.unseen} steps missing, in {gaps.gaps} gaps'


def load_run(path: Path) -> Run:
    """A run from a run folder or a bag (see the module docstring).

    Raises:
        LabError: no such folder, no experiences, unreadable JSON or journal.
        BagError: a bag that cannot be read.
    """
    from ginko_learner.errors import ModelFileError
    from ginko_learner.journal import read_journal

    path = Path(path).resolve()
    if not path.exists():
        raise LabError(f'{path}: no such run folder or bag')
    if _is_bag(path):
        bag_path: Optional[Path] = path
        folder = path.parent if path.is_file() or path.name == RUN_BAG else path
    else:
        folder = path
        bag_path = folder / RUN_BAG if (folder / RUN_BAG).exists() else None
    session = read_json(folder / 'session.json')
    summary = read_json(folder / 'summary.json')
    (learner, sim, planner), params_file = session_sections(
        session, ('ginko_learner', 'ginko_sim', 'ginko_planner'))
    profile = str((session or {}).get('profile') or profile_name(params_file))
    notes: list[str] = []
    bag = None
    if bag_path is not None:
        try:
            bag = open_bag(bag_path, salvage=True)
        except Exception as err:  # noqa: BLE001 - the journal may still do
            notes.append(f'cannot read parameters from {bag_path} ({err}); using session.json')
    params = _bag_parameters(bag, notes) if bag is not None else None
    if params is not None:
        source = 'bag'
    elif session is not None:
        params = {**DEFAULTS.strategy(), **learner}
        source = 'session'
    else:
        params = DEFAULTS.strategy()
        source = 'defaults'
    if not params.get('initial_model'):
        params['initial_model'] = str(default_initial_model_path())
    journal = folder / JOURNAL
    if journal.is_file() and path != bag_path:  # a bag named explicitly is read even so
        try:
            entries = list(read_journal(journal))
        except ModelFileError as err:
            raise LabError(str(err)) from err
        kind = 'journal'
    elif bag_path is not None:
        if bag is None:
            bag = open_bag(bag_path, salvage=True)  # says what is wrong with it
        entries = bag_entries(bag, params.get('sensor_names'))
        kind = 'bag'
        if bag.corrupt_chunks:
            notes.append(f'{bag.path}: {bag.corrupt_chunks} corrupt chunks skipped (their CRC '
                         'did not match)')
    else:
        raise LabError(f'{folder}: no journal ({JOURNAL}) and no bag to read experiences from')
    if not any(not isinstance(e, dict) for e in entries):
        raise LabError(f'{folder}: the run holds no experiences')
    note = gap_note(entries, 'the bag' if kind == 'bag' else 'the learner\'s journal')
    if note:
        notes.append(note)
    world = str(sim.get('world') or (summary or {}).get('world') or 'default')
    sim_seed = int(sim.get('seed', 0) or 0)
    seed: Any = (summary or {}).get('seed', sim_seed)
    steps = (summary or {}).get('steps')
    return Run(folder=folder, entries=entries, parameters=params, parameters_source=source,
               source=kind, world=world, sim_seed=sim_seed,
               seed=int(seed) if isinstance(seed, int) else None, summary=summary,
               wander_steps=int(steps) if isinstance(steps, int) and steps > 0 else None,
               offline=bool((session or {}).get('offline')), notes=notes, profile=profile,
               planner=planner)
