"""What `report` and `ablation` share: reading a run, replaying it, checking plans offline.

A run folder (``scripts/ginko run`` or ``up``) holds the learner's journal
(``memory/experiences.jsonl``), ``session.json`` (domain, params file, per-node overrides), often
a bag (``bag/``) and ``summary.json``. :func:`load_run` reads the experiences of a run folder
from its journal (or, without one, from its bag) and those of a bag named explicitly from the
bag (configurations and executed actions paired as the learner pairs them), and the learner's
parameters: the bag's latched ``/ginko/learner/parameters``, else the params file and overrides
of ``session.json``, else the defaults. :func:`replay` learns them again in a fresh memory,
which gives every step's :class:`Observation` (misclassified? model changed?), the regions per
action after every step and snapshots of the partitions.

:func:`check_tasks` is the offline plan check: plan with OQBs on a model, then execute each plan
step's action in the pure simulator until its next region is entered; a robot that stops making
progress, leaves the step's OQB or runs out of steps fails (or, ``reactive=True``, gets a patch
plan to the step's next region, as the reactive monitor does). The model is not changed.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from ginko_cli import CommandError

SNAPSHOT_STEPS = (25, 50, 100, 200)
"""The paper's figure sequence: partitions after these many experiences."""
LATER_STEPS = (500, 1000, 5000)
"""Later snapshots, to show how the partition goes on (with the end of the run)."""
JOURNAL = Path('memory') / 'experiences.jsonl'
PARAMETERS_TOPIC = '/ginko/learner/parameters'
LEARNER_DEFAULTS = {'repartitioning': 'incremental', 'consistency': 'active',
                    'boundary': 'conservative', 'passive_interval': 100, 'dead_band': 1e-6}
# The navigation tasks of `scripts/ginko run` in the default world (used when a run has no
# summary.json): the far corner needs going around both obstacles.
DEFAULT_TASKS = (((8.0, 8.0), (9.5, 9.5)), ((0.5, 0.5), (1.5, 1.5)), ((8.0, 8.0), (9.5, 9.5)),
                 ((4.5, 0.5), (5.5, 1.5)), ((1.0, 8.0), (2.0, 9.0)), ((0.5, 0.5), (1.5, 1.5)))
# More tasks of the default geometry whose straight route is blocked by obstacle A or B, so
# that the offline check has enough of them to tell 95 % from 80 %.
DETOUR_TASKS = (((8.0, 0.5), (9.5, 2.0)), ((1.0, 1.0), (2.0, 2.0)), ((4.5, 8.0), (5.5, 9.5)),
                ((8.0, 8.0), (9.5, 9.5)), ((4.5, 0.5), (5.5, 1.5)), ((8.0, 5.0), (9.5, 6.5)),
                ((0.5, 4.0), (2.0, 5.5)), ((4.5, 4.0), (5.5, 5.0)), ((8.0, 0.5), (9.5, 2.0)),
                ((1.0, 8.0), (2.0, 9.0)))


# ------------------------------------------------------------------------------------ runs


@dataclass
class Run:
    """A run folder's experiences and what is needed to learn them again."""

    folder: Path
    """Where the run's files are (and where its report goes)."""
    entries: list
    """Experiences and ``{'relearn': {...}}`` requests, in stream order."""
    parameters: dict
    """Learner parameters (``initial_model`` as a dict or a path)."""
    parameters_source: str
    """``'bag'``, ``'session'`` or ``'defaults'``."""
    source: str
    """``'journal'`` or ``'bag'``: where the experiences came from."""
    world: str = 'default'
    sim_seed: int = 0
    seed: Optional[int] = None
    """The wander's seed (summary.json), else the simulator's."""
    summary: Optional[dict] = None
    wander_steps: Optional[int] = None
    """Experiences of the wander (summary.json ``steps``); the rest came from navigation."""
    offline: bool = False
    """Made in-process by ``bench/experiment.py`` (pure simulator, no ROS graph)."""

    @property
    def label(self) -> str:
        """A short name: the folder and the seed."""
        return f'{self.folder.name} (seed {self.seed})'


def _read_json(path: Path) -> Optional[dict]:
    try:
        data = json.loads(path.read_text(encoding='utf-8'))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        raise CommandError(f'{path}: not readable JSON ({err})') from err
    if not isinstance(data, dict):
        raise CommandError(f'{path}: expected a JSON object')
    return data


def _is_bag(path: Path) -> bool:
    return (path.is_file() and path.suffix == '.mcap') or (
        path.is_dir() and (path / 'metadata.yaml').is_file()) or (
        path.is_dir() and any(path.glob('*.mcap')) and not (path / JOURNAL).exists())


def default_initial_model_path() -> str:
    """The shipped initial model (installed share folder, else the source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('ginko_learner')) / 'config'
        if (share / 'initial_model.yaml').is_file():
            return str(share / 'initial_model.yaml')
    except (ImportError, LookupError, ValueError):
        pass
    from ginko_cli.bootstrap import ROOT
    return str(ROOT / 'ginko_learner' / 'config' / 'initial_model.yaml')


def _session_parameters(session: Optional[dict]) -> tuple[dict, dict, bool]:
    """(learner parameters, simulator parameters, found) from session.json and its params."""
    import yaml
    learner: dict = {}
    sim: dict = {}
    if session is None:
        return learner, sim, False
    params_file = session.get('params')
    if params_file:
        try:
            data = yaml.safe_load(Path(params_file).read_text(encoding='utf-8')) or {}
        except (OSError, yaml.YAMLError):
            data = {}
        if isinstance(data, dict):
            for name, target in (('ginko_learner', learner), ('ginko_sim', sim)):
                section = data.get(name)
                if isinstance(section, dict) and isinstance(section.get('ros__parameters'),
                                                            dict):
                    target.update(section['ros__parameters'])
    nodes = session.get('nodes') or {}
    for name, target in (('ginko_learner', learner), ('ginko_sim', sim)):
        overrides = (nodes.get(name) or {}).get('parameters') or {}
        if isinstance(overrides, dict):
            target.update(overrides)
    return learner, sim, True


def _bag_parameters(bag: Path) -> Optional[dict]:
    from ginko_bag.reader import read_messages
    from ginko_learner.relearn import decode_string, parse_parameters
    try:
        for message in read_messages(bag, salvage=True, topics=[PARAMETERS_TOPIC]):
            return parse_parameters(decode_string(message.data).data)
    except Exception as err:  # noqa: BLE001 - any unreadable bag: fall back to the session
        print(f'ginko report: cannot read parameters from {bag} ({err}); using session.json')
    return None


def experiences_from_bag(bag: Path, sensor_names: Optional[Sequence[str]] = None) -> list:
    """The experiences of a bag as the learner built them (with relearn requests in place)."""
    from ginko_bag.errors import BagError
    from ginko_bag.reader import read_messages
    from ginko_learner.experience import ExperienceBuilder
    from ginko_learner.relearn import (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC,
                                       RELEARNS_TOPIC, decode_configuration,
                                       decode_executed_action, decode_string, parse_relearn)
    builder = ExperienceBuilder()
    experiences: list = []
    relearns = []
    names = tuple(sensor_names) if sensor_names else None
    topics = [CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, RELEARNS_TOPIC]
    try:
        for message in read_messages(bag, salvage=True, topics=topics):
            if message.topic == CONFIGURATION_TOPIC:
                c = decode_configuration(message.data)
                if names is None or c.names == names:
                    experiences.extend(builder.add_configuration(c.episode, c.step, c.values))
            elif message.topic == EXECUTED_ACTION_TOPIC:
                a = decode_executed_action(message.data)
                if a.success:
                    experiences.extend(builder.add_action(a.episode, a.step, a.action))
            else:
                relearns.append(parse_relearn(decode_string(message.data).data))
    except BagError as err:
        raise CommandError(f'{bag}: {err}') from err
    entries: list = []
    pending = sorted(relearns, key=lambda r: r.experiences)
    for i, exp in enumerate(experiences):
        while pending and pending[0].experiences <= i:
            entries.append({'relearn': dict(pending.pop(0).request)})
        entries.append(exp)
    entries.extend({'relearn': dict(r.request)} for r in pending)
    return entries


def load_run(path: Path) -> Run:
    """A run from a run folder or a bag (see the module docstring)."""
    from ginko_learner.errors import ModelFileError
    from ginko_learner.journal import read_journal
    path = Path(path).resolve()
    if not path.exists():
        raise CommandError(f'{path}: no such run folder or bag')
    if _is_bag(path):
        bag = path
        folder = path.parent if path.is_file() or path.name == 'bag' else path
    else:
        folder = path
        bag = folder / 'bag' if (folder / 'bag').exists() else None
    session = _read_json(folder / 'session.json')
    summary = _read_json(folder / 'summary.json')
    learner, sim, found = _session_parameters(session)
    params = _bag_parameters(bag) if bag is not None else None
    if params is not None:
        source = 'bag'
    elif found:
        params = {**LEARNER_DEFAULTS, **learner}
        source = 'session'
    else:
        params = dict(LEARNER_DEFAULTS)
        source = 'defaults'
    if not params.get('initial_model'):
        params['initial_model'] = default_initial_model_path()
    journal = folder / JOURNAL
    if journal.is_file() and path != bag:  # a bag named explicitly is read even with a journal
        try:
            entries = list(read_journal(journal))
        except ModelFileError as err:
            raise CommandError(str(err)) from err
        kind = 'journal'
    elif bag is not None:
        entries = experiences_from_bag(bag, params.get('sensor_names'))
        kind = 'bag'
    else:
        raise CommandError(f'{folder}: no journal ({JOURNAL}) and no bag to read experiences '
                           'from')
    if not any(not isinstance(e, dict) for e in entries):
        raise CommandError(f'{folder}: the run holds no experiences')
    world = str(sim.get('world') or (summary or {}).get('world') or 'default')
    sim_seed = int(sim.get('seed', 0) or 0)
    seed = (summary or {}).get('seed', sim_seed)
    steps = (summary or {}).get('steps')
    return Run(folder=folder, entries=entries, parameters=params, parameters_source=source,
               source=kind, world=world, sim_seed=sim_seed,
               seed=int(seed) if isinstance(seed, int) else None, summary=summary,
               wander_steps=int(steps) if isinstance(steps, int) and steps > 0 else None,
               offline=bool((session or {}).get('offline')))


# ------------------------------------------------------------------------------------ replay


@dataclass(frozen=True)
class Snapshot:
    """An action's partition after ``step`` experiences, with its data (the paper's figure)."""

    step: int
    action: str
    regions: tuple
    """CharacteristicRegion of the action, in tree order."""
    known_lower: Optional[tuple[float, ...]]
    known_upper: Optional[tuple[float, ...]]
    configs: np.ndarray
    """The action's data: configurations where it was executed (N, D)."""
    behaviours: np.ndarray
    """The behaviour observed at each of them (N, D)."""


@dataclass
class Replay:
    """A run learned again: per-step observations, region counts and partition snapshots."""

    observations: list
    region_counts: np.ndarray
    """(steps + 1, actions): regions of every action after k experiences."""
    actions: tuple[str, ...]
    snapshots: dict[int, dict[str, Snapshot]]
    """Partitions after each snapshot step and at the end (key: the step)."""
    memory: Any
    learn_seconds: float
    """Wall time of learning (observe and relearn calls only)."""
    initial_model: Any
    end_step: int = 0


def _snapshot(memory: Any, step: int, actions: Iterable[str]) -> dict[str, Snapshot]:
    out = {}
    for action in actions:
        configs, _, behaviours = memory.data(action)
        out[action] = Snapshot(step, action, tuple(memory.regions(action)), memory.known_lower,
                               memory.known_upper, configs, behaviours)
    return out


def replay(run: Run, *, snapshot_steps: Sequence[int] = SNAPSHOT_STEPS + LATER_STEPS,
           parameters: Optional[Mapping[str, Any]] = None) -> Replay:
    """Learn a run's entries again in a fresh memory (optionally with other parameters)."""
    from ginko_learner.errors import GinkoError
    from ginko_learner.initial_model import initial_model_from_dict, load_initial_model
    from ginko_learner.replay import apply_relearn, memory_from_parameters
    params = dict(run.parameters if parameters is None else parameters)
    try:
        source = params.get('initial_model')
        initial = (initial_model_from_dict(source) if isinstance(source, Mapping)
                   else load_initial_model(source))
        memory = memory_from_parameters(params, initial)
    except (GinkoError, TypeError, ValueError) as err:
        raise CommandError(f'{run.folder}: unusable learner parameters ({err})') from err
    actions = memory.actions
    steps = sorted({int(s) for s in snapshot_steps if s > 0})
    n_exp = sum(1 for e in run.entries if not isinstance(e, dict))
    counts = np.empty((n_exp + 1, len(actions)), dtype=np.int32)
    counts[0] = [memory.n_regions(a) for a in actions]
    observations = []
    snapshots: dict[int, dict[str, Snapshot]] = {}
    learn = 0.0
    k = 0
    for entry in run.entries:
        if isinstance(entry, dict):
            t0 = time.perf_counter()
            try:
                apply_relearn(memory, entry['relearn'])
            except GinkoError:
                pass  # the live learner refused it too
            learn += time.perf_counter() - t0
            counts[k] = [memory.n_regions(a) for a in actions]
            continue
        t0 = time.perf_counter()
        try:
            obs = memory.observe(entry.before, entry.action, entry.after)
        except GinkoError:
            continue  # the live learner skipped it as well
        learn += time.perf_counter() - t0
        observations.append(obs)
        k += 1
        counts[k] = counts[k - 1] if not obs.repartitioned and not obs.misclassified else [
            memory.n_regions(a) for a in actions]
        if k in steps:
            snapshots[k] = _snapshot(memory, k, actions)
    counts = counts[:k + 1]
    snapshots[k] = _snapshot(memory, k, actions)
    return Replay(observations, counts, tuple(actions), snapshots, memory, learn, initial, k)


# ------------------------------------------------------------------------------------ plans


@dataclass
class TaskCheck:
    """One navigation task executed offline on a fixed model."""

    start: tuple[float, ...]
    goal_lower: tuple[float, ...]
    goal_upper: tuple[float, ...]
    planned: bool
    success: bool
    plan_steps: int = 0
    """Steps of the first plan (monitored actions)."""
    expected_steps: float = 0.0
    """Action steps the first plan expects (from the regions' mean change; 0 if unknown)."""
    action_steps: int = 0
    """Action steps executed."""
    patch_plans: int = 0
    message: str = ''
    path: list = field(default_factory=list)
    """Positions visited (true positions of the simulated robot)."""

    def as_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != 'path'}
        d['start'] = list(self.start)
        d['goal_lower'] = list(self.goal_lower)
        d['goal_upper'] = list(self.goal_upper)
        return d


def task_list(run: Run, *, detours: bool = True) -> list[tuple[tuple, tuple]]:
    """The run's navigation tasks (summary.json, else `run`'s), plus the detour set."""
    tasks: list[tuple[tuple, tuple]] = []
    for t in (run.summary or {}).get('tasks') or []:
        try:
            tasks.append((tuple(float(v) for v in t['goal_lower']),
                          tuple(float(v) for v in t['goal_upper'])))
        except (KeyError, TypeError, ValueError):
            continue
    if not tasks:
        tasks = [tuple(map(tuple, t)) for t in DEFAULT_TASKS]
    if detours:
        tasks += [tuple(map(tuple, t)) for t in DETOUR_TASKS]
    return tasks


def _progress(before: np.ndarray, after: np.ndarray, behaviour: Sequence[int],
              threshold: float) -> bool:
    return any(b and b * (a - c) > threshold for b, c, a in zip(behaviour, before, after))


def execute_task(sim: Any, model: Any, start: Sequence[float], goal: Any, *,
                 cost: str = 'steps', reactive: bool = False, max_patches: int = 5,
                 max_steps: int = 2000, stuck_after: int = 5) -> TaskCheck:
    """Plan from ``start`` to ``goal`` on ``model`` and execute the plan in ``sim``.

    Each plan step's action is repeated until its next region is entered. The step fails when
    the robot leaves the step's OQB first, or makes no progress in the expected direction (more
    than a tenth of a step) ``stuck_after`` times in a row; with ``reactive`` a patch plan from
    there to the step's next region replaces it (at most ``max_patches`` times).
    """
    from ginko_planner.errors import PlanningError
    from ginko_planner.oqb import plan as make_plan
    config = sim.reset(start)
    check = TaskCheck(tuple(float(v) for v in start), goal.lower, goal.upper, False, False)
    check.path.append(sim.position)
    try:
        current = make_plan(model, config, goal, cost=cost)
    except PlanningError as err:
        check.message = f'no plan: {err}'
        return check
    check.planned = True
    check.plan_steps = len(current.steps)
    check.expected_steps = float(current.expected_steps)
    threshold = 0.1 * sim.step_size
    index = 0
    while index < len(current.steps):
        step = current.steps[index]
        stuck = 0
        failure = ''
        while not step.next_region.contains(tuple(config)):
            if goal.contains(tuple(config)):
                break
            if not step.oqb.contains(tuple(config)):
                failure = f'left the OQB of step {index} ({step.action})'
            elif stuck >= stuck_after:
                failure = f'blocked in step {index} ({step.action})'
            elif check.action_steps >= max_steps:
                check.message = f'step limit {max_steps} reached'
                return check
            if failure:
                break
            before = config
            config = sim.step(step.action)
            check.action_steps += 1
            check.path.append(sim.position)
            stuck = 0 if _progress(before, config, step.expected_behaviour, threshold) \
                else stuck + 1
        if goal.contains(tuple(config)):
            break
        if failure:
            if not reactive or check.patch_plans >= max_patches:
                check.message = failure
                return check
            try:
                patch = make_plan(model, config, step.next_region, cost=cost)
            except PlanningError as err:
                check.message = f'{failure}; no patch plan: {err}'
                return check
            check.patch_plans += 1
            current = current.with_patch(index, patch) if patch.steps else current
            index = 0 if patch.steps else index + 1
            continue
        index += 1
    check.success = bool(goal.contains(tuple(config)))
    check.message = 'reached the goal' if check.success else 'plan ended outside the goal'
    return check


def check_tasks(model: Any, world_name: str, tasks: Sequence[tuple[tuple, tuple]], *,
                seed: int = 0, cost: str = 'steps', reactive: bool = False) -> list[TaskCheck]:
    """Every task from the centre of the previous task's goal (the first from the start)."""
    from ginko_planner.oqb import PlanningModel, goal_box
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    world = load_world(world_name)
    sim = Simulator(world, seed=seed)
    planning = PlanningModel(model)
    dim = planning.dim
    out = []
    start: tuple[float, ...] = tuple(world.start)
    axes = position_axes(world)
    for lower, upper in tasks:
        if len(lower) == 2 and dim != 2:  # a goal on (x, y): every other sensor unbounded
            lo, hi = [-math.inf] * dim, [math.inf] * dim
            for k, i in enumerate(axes):
                lo[i], hi[i] = lower[k], upper[k]
            goal = goal_box(lo, hi)
        else:
            goal = goal_box(lower, upper)
        if goal.dim != dim or len(world.sensors) != dim:
            raise CommandError(f'task goal {lower}..{upper} has {goal.dim} dimensions; the '
                               f'model has {dim} sensors')
        out.append(execute_task(sim, planning, start, goal, cost=cost, reactive=reactive))
        start = tuple(0.5 * (a + b) for a, b in zip(lower, upper))
    return out


def position_axes(world: Any) -> tuple[int, int]:
    """Indices of the x and y position sensors in the world's configuration."""
    x = next(i for i, s in enumerate(world.sensors) if s.kind == 'position' and s.axis == 0)
    y = next(i for i, s in enumerate(world.sensors) if s.kind == 'position' and s.axis == 1)
    return x, y


def navigate_tasks(memory: Any, world_name: str, tasks: Sequence[tuple[tuple, tuple]], *,
                   seed: int = 0, cost: str = 'steps') -> Optional[list[TaskCheck]]:
    """The tasks by the planner's navigation loop in the pure simulator, learning on the way.

    ``ginko_planner.navigation.Navigator`` (what the planner node runs) on a copy of
    ``memory``: plans, reactive monitoring, relearning and exploration, every step learned, the
    model carried from task to task as in a live run. None when the loop is not installed.
    """
    import copy
    try:
        from ginko_planner.navigation import Navigator
    except ImportError:
        return None
    from ginko_learner.errors import GinkoError
    from ginko_planner.oqb import goal_box
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    world = load_world(world_name)
    sim = Simulator(world, seed=seed)
    learner = copy.deepcopy(memory)
    path: list = []

    def world_step(action: str) -> list[float]:
        config = sim.step(action).tolist()
        path.append(sim.position)
        return config

    navigator = Navigator(world_step, learner, cost=cost, seed=seed)
    out = []
    start: tuple[float, ...] = tuple(world.start)
    axes = position_axes(world)
    dim = len(world.sensors)
    for lower, upper in tasks:
        lo, hi = [-math.inf] * dim, [math.inf] * dim
        for k, i in enumerate(axes):
            lo[i], hi[i] = lower[k], upper[k]
        goal = goal_box(lo, hi)
        config = sim.reset(start)
        path = [sim.position]
        try:
            result = navigator.navigate(config.tolist(), goal)
        except GinkoError as err:  # a task the loop refuses counts as failed
            out.append(TaskCheck(tuple(start), goal.lower, goal.upper, False, False,
                                 message=f'navigation refused: {err}', path=path))
            start = tuple(0.5 * (a + b) for a, b in zip(lower, upper))
            continue
        plans = list(getattr(result, 'plans', ()) or ())
        out.append(TaskCheck(tuple(start), goal.lower, goal.upper, bool(plans), result.success,
                             plan_steps=int(plans[0]) if plans else 0,
                             action_steps=int(result.steps_taken),
                             patch_plans=int(result.patch_plans), message=result.message,
                             path=path))
        start = tuple(0.5 * (a + b) for a, b in zip(lower, upper))
    return out


def task_summary(checks: Sequence[TaskCheck]) -> dict:
    """Success rate, mean plan length, action steps and patch plans of checked tasks."""
    n = len(checks)
    ok = [c for c in checks if c.success]
    planned = [c for c in checks if c.planned]
    return {
        'tasks': n, 'planned': len(planned), 'succeeded': len(ok),
        'success_rate': len(ok) / n if n else None,
        'mean_plan_steps': (float(np.mean([c.plan_steps for c in planned])) if planned
                            else None),
        'mean_expected_steps': (float(np.mean([c.expected_steps for c in planned]))
                                if planned else None),
        'mean_action_steps_succeeded': (float(np.mean([c.action_steps for c in ok])) if ok
                                        else None),
        'patch_plans': int(sum(c.patch_plans for c in checks)),
    }


# ------------------------------------------------------------------------------------ noise


def _sign_probabilities(d: float, sd: float, band: float) -> tuple[float, float, float]:
    """P(change reads -1, 0, +1) for a change d plus Gaussian noise of deviation sd."""
    if sd <= 0.0:
        return (float(d < -band), float(abs(d) <= band), float(d > band))
    root = sd * math.sqrt(2.0)
    below = 0.5 * math.erfc((band - d) / root)     # P(change > band)
    above = 0.5 * math.erfc((band + d) / root)     # P(change < -band)
    return (above, max(0.0, 1.0 - above - below), below)


def noise_floor(run: Run, dead_band: Any, *, limit: Optional[int] = None,
                quadrature: int = 16) -> Optional[float]:
    """The lowest misclassification rate any model could reach on a run's experiences.

    The Bayes error of predicting each step's behaviour from its configuration: for every
    experience the exact world (no noise, no slip) is put at the recorded configuration and
    takes the same action, which gives the true change of every sensor; the world's sensor
    noise (a change carries the noise of two readings, deviation sqrt(2) sigma) and, inside a
    slip patch, the random progress (uniform, integrated by ``quadrature`` points) and sideways
    drift (Gaussian) give each sensor's probabilities of reading -1, 0 or +1 with the learner's
    dead band. The best prediction is the most probable behaviour; the floor is the mean
    probability that the observed one differs from it. Approximate where noise hides whether
    the robot touches a wall. None for a world without noise or slip.
    """
    from ginko_learner.behaviour import check_dead_band
    from ginko_sim.errors import GinkoSimError
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    world = load_world(run.world)
    if not world.has_noise and not world.slip_patches:
        return None
    exact = Simulator(replace(world, slip_patches=()), noise_scale=0.0)
    experiences = [e for e in run.entries if not isinstance(e, dict)]
    if limit is not None:
        experiences = experiences[-limit:]
    band = [float(v) for v in check_dead_band(dead_band, len(world.sensors))]
    noise = [math.sqrt(2.0) * s.noise_sigma for s in world.sensors]
    us = [(k + 0.5) / quadrature for k in range(quadrature)]
    total = 0.0
    checked = 0
    for exp in experiences:
        try:
            before = exact.reset(exp.before)
        except GinkoSimError:
            continue  # noise put the reading inside a wall: no exact counterpart
        position = exact.position
        action = world.action(exp.action)
        change = (exact.step(exp.action) - before).tolist()
        patch = next((p for p in world.slip_patches if p.rect.contains(position)), None)
        accuracy = 1.0
        for i, sensor in enumerate(world.sensors):
            sd = noise[i]
            if patch is not None and sensor.kind == 'position':
                if sensor.axis == action.axis:  # progress scaled by U(low, high), then blocked
                    free = abs(change[i])
                    low, high = patch.progress
                    probs = [0.0, 0.0, 0.0]
                    for u in us:
                        d = action.sign * min(world.step_size * (low + (high - low) * u), free)
                        for j, p in enumerate(_sign_probabilities(d, sd, band[i])):
                            probs[j] += p / quadrature
                    accuracy *= max(probs)
                    continue
                sd = math.hypot(sd, patch.drift_sigma)
            accuracy *= max(_sign_probabilities(change[i], sd, band[i]))
        total += 1.0 - accuracy
        checked += 1
    return total / checked if checked else None


def finite(value: float) -> Optional[float]:
    """A float for JSON: None for NaN and infinities."""
    if value is None or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def json_safe(value: Any) -> Any:
    """``value`` for strict JSON: NaN and infinite floats become None, tuples lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return json_safe(value.item())
    return value
