"""The paper's experiment as a report: report.md, report.json and the figures of runs.

From each run's journal (or bag) the experiences are learned again in a fresh memory with the
run's learner parameters (``ginko_lab.replay``), which gives every step's observation. Several
runs (seeds) are pooled. :func:`write_report` writes into ``out`` (default: the run folder):

* ``report.md``: the acceptance numbers, the method, the figures, tables
  (``ginko_lab.report_markdown``);
* ``report.json``: the numbers, for scripts (rates as fractions, ``null`` for not defined);
* ``partitions_move_right.png`` (the paper's figure sequence, steps 25, 50, 100, 200),
  ``partitions_final.png`` (every action at the end), ``misclassification.png``,
  ``repartition.png``, ``regions.png`` and ``planning.png`` (``ginko_lab.figures``).

``scripts/ginko report`` and, at its end, ``scripts/ginko run`` call it.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from ginko_lab.acceptance import acceptance
from ginko_lab.decay import DecayJudgement, judge_decay
from ginko_lab.errors import LabError
from ginko_lab.first_split import first_split, median_delay
from ginko_lab.figures import (FIGURES, figure_final, figure_planning, figure_rate,
                               figure_regions, figure_sequence)
from ginko_lab.jsonable import finite, json_safe
from ginko_lab.noise import noise_floor
from ginko_lab.profiles import PROFILES, apply_profile
from ginko_lab.replay import Replay, replay
from ginko_lab.report_markdown import render_markdown
from ginko_lab.runs import Run, load_run
from ginko_lab.tasks import TaskCheck, check_tasks, navigate_tasks, task_list, task_summary

__all__ = ['PROFILES', 'default_out', 'misclassification_keys', 'write_report']

"""The settings a report can say its runs were made with (``report.json``'s ``profile``)."""


def default_out(paths: Sequence[Path]) -> Path:
    """The run folder of one run; for several, their common parent."""
    folders = []
    for p in paths:
        p = Path(p).resolve()
        folders.append(p.parent if p.is_file() or p.name == 'bag' else p)
    if len(folders) == 1:
        return folders[0]
    common = Path(os.path.commonpath([str(f) for f in folders]))
    if common == Path(common.anchor):
        raise LabError('several runs share no folder: give --out')
    return common


def _rate_json(analysis: Any) -> dict[str, Any]:
    fit = analysis.fit
    return {
        'windows': [{'start': s, 'end': e, 'events': c, 'steps': x, 'rate': r}
                    for s, e, c, x, r in zip(analysis.windows.start, analysis.windows.end,
                                             analysis.windows.count,
                                             analysis.windows.exposure, analysis.windows.rate)],
        'first_steps': analysis.first_steps, 'first_rate': analysis.first_rate,
        'last_steps': analysis.last_steps, 'last_rate': analysis.last_rate,
        'fall': finite(analysis.fall),
        'decay_rate': finite(fit.decay_rate),
        'decay_rate_ci95': [finite(fit.ci95[0]), finite(fit.ci95[1])],
        'decay_rate_unbounded': not math.isfinite(fit.decay_rate) and fit.events > 0,
        'rate0': finite(fit.rate0), 'half_life': finite(fit.half_life),
        'lr_statistic': finite(fit.lr_statistic), 'p_value': finite(fit.p_value),
        'constant_rate': finite(fit.constant_rate), 'events': fit.events,
        'per_run': [{'first_rate': a, 'last_rate': b} for a, b in analysis.per_run],
    }


def write_report(run_dirs: Sequence[Path], out: Optional[Path] = None, *, plans: bool = True,
                 say: Callable[[str], None] = print, profile: Optional[str] = None) -> Path:
    """Report one run or pool several (seeds); return the path of report.md.

    ``scripts/ginko report RUN... [--out DIR] [--no-plans] [--profile NAME]`` from Python;
    ``say`` gets the progress lines. ``profile`` learns and plans the runs as that profile
    would (``ginko_lab.profiles.apply_profile``); by default each run's own.

    Raises:
        LabError: a run that cannot be read or learned again, an unusable ``out``.
        BagError: a bag that cannot be read.
    """
    from ginko_lab.analysis import analyse_rate, event_flags, window_counts
    from ginko_sim.errors import GinkoSimError
    from ginko_sim.world import load_world
    started = time.monotonic()
    if not run_dirs:
        raise LabError('no run to report')
    runs: list[Run] = [load_run(Path(p)) for p in run_dirs]
    if profile is not None:
        for r in runs:
            apply_profile(r, profile)
    for r in runs:
        for note in r.notes:
            say(f'ginko report: {note}')
    out = Path(out).resolve() if out is not None else default_out(run_dirs)
    _check_out(out)
    worlds = {r.world for r in runs}
    if len(worlds) > 1:
        raise LabError(f'the runs are of different worlds {sorted(worlds)}: report them '
                       'separately')
    try:
        world = load_world(runs[0].world)
    except GinkoSimError as err:
        raise LabError(f'world {runs[0].world!r}: {err}') from err
    replays: list[Replay] = []
    for r in runs:
        count = sum(1 for e in r.entries if not isinstance(e, dict))
        say(f'replaying {r.folder} ({r.source}, {count} experiences, parameters from '
            f'{r.parameters_source}) ...')
        replays.append(replay(r))
    sensors = replays[0].memory.sensor_names
    lengths = [min(r.wander_steps or len(p.observations), len(p.observations))
               for r, p in zip(runs, replays)]
    n = min(lengths)
    mis_runs = [event_flags(p.observations, 'misclassified')[:n] for p in replays]
    rep_runs = [event_flags(p.observations, 'repartitioned')[:n] for p in replays]
    mis = analyse_rate(mis_runs)
    rep = analyse_rate(rep_runs)
    floors = []
    if world.has_noise or world.slip_patches:
        for r, p in zip(runs, replays):  # each run with the band its learner used (found)
            value = noise_floor(r, p.memory.dead_band, limit=mis.last_steps)
            if value is not None:
                floors.append(value)
    floor = float(np.mean(floors)) if floors else None

    planning, shown = _planning(runs, replays, say) if plans else ({}, _Shown())
    live = _live(runs)
    if live is not None:
        planning['live'] = live
    rates = {key: (planning.get(key) or {}).get('success_rate') for key in (
        'initial_reactive', 'learned_reactive', 'learned_navigator', 'initial_navigator',
        'live')}
    steps = {key: (planning.get(key) or {}).get('mean_action_steps') for key in (
        'learned_navigator', 'initial_navigator')}
    say('judging the decay (overdispersion, seeds, shapes) ...')
    judgement = _judge(mis_runs)
    nav_learned, nav_source = next(
        ((rates[key], src) for key, src in (('live', 'live'), ('learned_navigator', 'navigator'),
                                            ('learned_reactive', 'offline'))
         if rates[key] is not None), (None, None))

    say('drawing figures ...')
    figure_sequence(out / FIGURES[0], replays[0], world, sensors,
                    action=_sequence_action(replays[0].actions))
    figure_final(out / FIGURES[1], replays[0], world, sensors)
    figure_rate(out / FIGURES[2], mis, [window_counts(f) for f in mis_runs],
                what='misclassification', floor=floor)
    figure_rate(out / FIGURES[3], rep, [window_counts(f) for f in rep_runs], what='repartition')
    figure_regions(out / FIGURES[4], replays, lengths, sensors)
    made = list(FIGURES[:5])
    if shown.initial or shown.learned:
        bars = {'initial model (fixed)': rates['initial_reactive'],
                'learned model (fixed)': rates['learned_reactive']}
        if rates['initial_navigator'] is not None:
            bars['initial, learning on'] = rates['initial_navigator']
        if rates['learned_navigator'] is not None:
            bars['learned, learning on'] = rates['learned_navigator']
        if rates['live'] is not None:
            bars['learned, live run'] = rates['live']
        figure_planning(out / FIGURES[5], world, shown.initial, shown.navigated or shown.learned,
                        bars, learned_title=('learned model, learning on' if shown.navigated
                                             else 'learned model (fixed)'))
        made.append(FIGURES[5])

    final_counts = {a: float(np.mean([p.region_counts[-1, j] for p in replays]))
                    for j, a in enumerate(replays[0].actions)}
    splits = [first_split(p, steps=n) for p in replays]
    data = {
        'runs': [str(r.folder) for r in runs], 'world': world.name,
        'profile': (runs[0].profile if len({r.profile for r in runs}) == 1 else
                    sorted({r.profile for r in runs})),
        'first_split_delay_steps': median_delay(splits),
        'first_split_per_seed': [{'seed': r.seed, **s.as_dict()} for r, s in zip(runs, splits)],
        'seeds': [r.seed for r in runs],
        'steps_analysed': n, 'experiences': [len(p.observations) for p in replays],
        'source': [r.source for r in runs], 'offline': [r.offline for r in runs],
        'parameters_source': [r.parameters_source for r in runs],
        'learner': {k: v for k, v in runs[0].parameters.items() if k != 'initial_model'},
        # the band each run's learner used (found from its data where asked), and the noise
        'dead_band_used': [list(p.memory.dead_band) for p in replays],
        'noise_sigma_found': [list(p.memory.noise_estimate.sigma)
                              if p.memory.noise_estimate else None for p in replays],
        **misclassification_keys(mis, judgement),
        'repartition_decay_rate': finite(rep.fit.decay_rate),
        'repartition_decay_p_value': finite(rep.fit.p_value),
        'regions_initial': float(np.mean([p.region_counts[0].sum() for p in replays])),
        'regions_after_wander': float(np.mean([
            p.region_counts[min(n, p.region_counts.shape[0] - 1)].sum() for p in replays])),
        'regions_final': float(sum(final_counts.values())),
        'regions_final_per_action': final_counts,
        'nav_success_learned': nav_learned, 'nav_success_learned_source': nav_source,
        'nav_success_learned_offline': rates['learned_reactive'],
        'nav_success_learned_navigator': rates['learned_navigator'],
        'nav_success_learned_live': rates['live'],
        'nav_success_initial': rates['initial_reactive'],
        'nav_success_initial_navigator': rates['initial_navigator'],
        'nav_steps_learned': steps['learned_navigator'],
        'nav_steps_initial': steps['initial_navigator'],
        'plan_success_learned_fixed': rates['learned_reactive'],
        'plan_success_initial_fixed': rates['initial_reactive'],
        'noise_floor': floor,
        'misclassification': _rate_json(mis), 'repartition': _rate_json(rep),
        'planning': planning, 'learn_seconds': [round(p.learn_seconds, 3) for p in replays],
        'figures': made,
    }
    data['acceptance'] = acceptance(data, world)
    (out / 'report.json').write_text(json.dumps(json_safe(data), indent=2, allow_nan=False)
                                     + '\n')
    md = render_markdown(data, mis, rep, runs, world, judgement)
    path = out / 'report.md'
    path.write_text(md)
    say(f'report of {len(runs)} run(s) in {time.monotonic() - started:.1f} s: {out}')
    return path


def _sequence_action(actions: Sequence[str]) -> str:
    """The paper's figure shows move_right; a world without it shows its first action."""
    return 'move_right' if 'move_right' in actions else actions[0]


def _judge(mis_runs: Sequence[np.ndarray]) -> Optional[DecayJudgement]:
    """``judge_decay`` of the misclassifications; None when there is too little to judge."""
    from ginko_learner.errors import InvalidDataError
    try:
        return judge_decay(mis_runs)
    except InvalidDataError:
        return None


def misclassification_keys(mis: Any, judgement: Optional[DecayJudgement]) -> dict[str, Any]:
    """report.json's keys of the misclassification rate: its fall, the one-exponential fit
    (``ginko_lab.analysis``) and the decay judgement (``ginko_lab.decay``; issue 16, item 2),
    the judgement's keys null when there is too little to judge."""
    fit = mis.fit
    keys: dict[str, Any] = {
        'misclassification_first_1000': mis.first_rate,
        'misclassification_last_5000': mis.last_rate,
        'first_window_steps': mis.first_steps, 'last_window_steps': mis.last_steps,
        'misclassification_fall': finite(mis.fall),
        'decay_rate': finite(fit.decay_rate),
        'decay_rate_ci95': [finite(fit.ci95[0]), finite(fit.ci95[1])],
        'decay_p_value': finite(fit.p_value),
    }
    if judgement is None:
        return {**keys, 'decay_dispersion': None, 'decay_p_value_quasi': None,
                'decay_p_value_seeds': None, 'decay_shape_p_value': None,
                'decay_best_shape': None, 'decay_judgement': None}
    return {**keys,
        'decay_dispersion': finite(judgement.dispersion),
        'decay_p_value_quasi': finite(judgement.p_value_quasi),
        'decay_p_value_seeds': (None if judgement.p_value_seeds is None
                                else finite(judgement.p_value_seeds)),
        'decay_shape_p_value': finite(judgement.shape_p_value),
        'decay_best_shape': judgement.best_shape,
        'decay_judgement': {
            'dispersion_seeds': (None if judgement.dispersion_seeds is None
                                 else finite(judgement.dispersion_seeds)),
            'c_hat': finite(judgement.c_hat),
            'p_value_poisson': finite(judgement.p_value_poisson),
            'shape_test': judgement.shape_test,
            'delta_qaic': {k: finite(v) for k, v in judgement.delta_qaic().items()},
            'seed_decay_rates': [finite(v) for v in judgement.seed_decay_rates],
            'seed_best_shapes': list(judgement.seed_best_shapes),
            'summary': judgement.summary(),
        },
    }


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise LabError(f'--out {out} exists and is not a folder')
    out.mkdir(parents=True, exist_ok=True)
    for name in (*FIGURES, 'report.json', 'report.md'):  # never write through a planted link
        if (out / name).is_symlink():
            raise LabError(f'refusing to write {out / name}: it is a symbolic link')


@dataclass
class _Shown:
    """The first run's task checks, drawn in planning.png."""

    initial: list[TaskCheck] = field(default_factory=list)
    learned: list[TaskCheck] = field(default_factory=list)
    navigated: list[TaskCheck] = field(default_factory=list)


def _planning(runs: Sequence[Run], replays: Sequence[Replay],
              say: Callable[[str], None]) -> tuple[dict[str, Any], _Shown]:
    """The offline plan checks of every run's tasks, initial and learned model, and the
    navigation loop learning on; their summaries and the first run's checks."""
    from ginko_learner.errors import GinkoError
    shown = _Shown()
    say('checking plans offline (initial and learned model) ...')
    try:
        groups: dict[str, list[TaskCheck]] = {'initial_simple': [], 'initial_reactive': [],
                                              'learned_simple': [], 'learned_reactive': [],
                                              'learned_expected_steps': []}
        for k, (r, p) in enumerate(zip(runs, replays)):
            tasks = task_list(r)
            initial_model = p.initial_model.regions()
            learned_model = p.memory.model()
            for key, model, reactive, cost in (
                    ('initial_simple', initial_model, False, 'steps'),
                    ('initial_reactive', initial_model, True, 'steps'),
                    ('learned_simple', learned_model, False, 'steps'),
                    ('learned_reactive', learned_model, True, 'steps'),
                    ('learned_expected_steps', learned_model, True, 'expected_steps')):
                checks = check_tasks(model, r.world, tasks, seed=r.sim_seed,
                                     cost=cost,  # type: ignore[arg-type]  # a Cost literal
                                     reactive=reactive, oqb=r.planner.get('oqb', 'sweep'))
                groups[key].extend(checks)
                if k == 0 and key == 'initial_reactive':
                    shown.initial = checks
                if k == 0 and key == 'learned_reactive':
                    shown.learned = checks
        say('navigating the tasks offline with learning on (the planner\'s loop), from the '
            'learned and from the initial model ...')
        navigated: dict[str, list[TaskCheck]] = {'learned_navigator': [],
                                                 'initial_navigator': []}
        for k, (r, p) in enumerate(zip(runs, replays)):
            for key, memory in (('learned_navigator', p.memory),
                                ('initial_navigator', _initial_memory(r, p))):
                trips = navigate_tasks(memory, r.world, task_list(r), seed=r.sim_seed,
                                       planner=r.planner)
                if trips is None:
                    break
                navigated[key].extend(trips)
                if k == 0 and key == 'learned_navigator':
                    shown.navigated = trips
        planning: dict[str, Any] = {key: task_summary(v) for key, v in groups.items()}
        planning.update({key: task_summary(v) for key, v in navigated.items() if v})
        planning['tasks'] = [c.as_dict() for c in groups['learned_reactive']]
    except (LabError, GinkoError) as err:
        say(f'offline plan check skipped: {err}')
        return {'skipped': str(err)}, shown
    return planning, shown


def _initial_memory(run: Run, replay_: Replay) -> Any:
    """A fresh memory holding only the run's initial model, with its learner parameters."""
    from ginko_learner.replay import memory_from_parameters
    return memory_from_parameters(run.parameters, replay_.initial_model)


def _live(runs: Sequence[Run]) -> Optional[dict[str, Any]]:
    """The live runs' navigation tasks (summary.json), pooled; None without any."""
    tasks = [t for r in runs for t in ((r.summary or {}).get('tasks') or [])]
    if not tasks:
        return None
    ok = sum(bool(t.get('success')) for t in tasks)
    return {'tasks': len(tasks), 'succeeded': ok, 'success_rate': ok / len(tasks),
            'mean_steps_taken': float(np.mean([t.get('steps_taken', 0) for t in tasks])),
            'patch_plans': int(sum(t.get('patch_plans', 0) for t in tasks)),
            'replans': int(sum(t.get('replans', 0) for t in tasks))}
