"""`scripts/ginko report RUN [RUN ...]`: the paper's experiment as a report with pictures.

From each run's journal (or bag) the experiences are learned again in a fresh memory with the
run's learner parameters (:mod:`ginko_cli.experiment`), which gives every step's observation.
Several runs (seeds) are pooled. Writes into ``--out`` (default: the run folder):

* ``report.md``: the acceptance numbers, the method, the figures, tables;
* ``report.json``: the numbers, for scripts (rates as fractions, ``null`` for not defined);
* ``partitions_move_right.png`` (the paper's figure sequence, steps 25, 50, 100, 200),
  ``partitions_final.png`` (every action at the end), ``misclassification.png``,
  ``repartition.png``, ``regions.png`` and ``planning.png``.

Other commands call :func:`write_report` (``scripts/ginko run`` at its end).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from ginko_cli import CommandError
from ginko_cli.experiment import (LATER_STEPS, SNAPSHOT_STEPS, Replay, Run, Snapshot, TaskCheck,
                                  check_tasks, finite, json_safe, load_run, navigate_tasks,
                                  noise_floor, position_axes, replay, task_list, task_summary)

FIGURES = ('partitions_move_right.png', 'partitions_final.png', 'misclassification.png',
           'repartition.png', 'regions.png', 'planning.png')
# Fixed colours per behaviour label, so every figure reads the same.
COLOURS = {'x+': '#1f77b4', 'x-': '#ff7f0e', 'y+': '#2ca02c', 'y-': '#9467bd',
           'no change': '#d62728'}
SPARE_COLOURS = ('#8c564b', '#e377c2', '#bcbd22', '#17becf', '#7f7f7f', '#aec7e8', '#ffbb78',
                 '#98df8a', '#c5b0d5', '#c49c94')
ACCEPT_FALL = 10.0
ACCEPT_P = 0.01
ACCEPT_NAV = 0.95
NOISE_TOLERANCE = 0.03  # "within a few points" of the noise floor


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('runs', nargs='+', type=Path, metavar='RUN_DIR_OR_BAG',
                        help='run folders (or bags); several are pooled as seeds')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder for report.md, report.json and the figures (default: the '
                             'run folder; for several runs their common parent)')
    parser.add_argument('--no-plans', action='store_true',
                        help='skip the offline plan checks (faster)')


def run(args: argparse.Namespace) -> int:
    path = write_report(args.runs, args.out, plans=not args.no_plans)
    print(f'wrote {path}')
    return 0


def _default_out(paths: Sequence[Path]) -> Path:
    folders = []
    for p in paths:
        p = Path(p).resolve()
        folders.append(p.parent if p.is_file() or p.name == 'bag' else p)
    if len(folders) == 1:
        return folders[0]
    common = Path(os.path.commonpath([str(f) for f in folders]))
    if common == Path(common.anchor):
        raise CommandError('several runs share no folder: give --out')
    return common


# ------------------------------------------------------------------------------------ labels


def behaviour_label(behaviour: Sequence[int], sensors: Sequence[str]) -> str:
    """'x+', 'y-', 'x+ y-' or 'no change' (the paper's qualitative behaviour in words)."""
    parts = [f'{s}{"+" if b > 0 else "-"}' for s, b in zip(sensors, behaviour) if b]
    return ' '.join(parts) if parts else 'no change'


def _on_plane(behaviour: Sequence[int], xi: int, yi: int) -> tuple[int, int]:
    return (int(behaviour[xi]), int(behaviour[yi]))


def _count(n: int, one: str, many: str = '') -> str:
    return f'{n} {one if n == 1 else (many or one + "s")}'


def _colour(label: str, extra: dict[str, str]) -> str:
    if label in COLOURS:
        return COLOURS[label]
    if label not in extra:
        extra[label] = SPARE_COLOURS[len(extra) % len(SPARE_COLOURS)]
    return extra[label]


# ------------------------------------------------------------------------------------ figures


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    plt.rcParams.update({'font.size': 10, 'axes.titlesize': 11, 'axes.labelsize': 10,
                         'legend.fontsize': 9, 'figure.dpi': 100})
    return plt


def _draw_world(ax, world, *, cspace: bool = True) -> None:
    from matplotlib.patches import Rectangle
    (x0, y0), (x1, y1) = world.room.lower, world.room.upper
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.5, ec='black',
                           zorder=4))
    r = world.robot_radius
    for ob in world.obstacles:
        (a, b), (c, d) = ob.rect.lower, ob.rect.upper
        ax.add_patch(Rectangle((a, b), c - a, d - b, fc='0.55', ec='black', lw=1.0,
                               hatch='//', alpha=0.9, zorder=3))
        ax.text(0.5 * (a + c), 0.5 * (b + d), ob.name, ha='center', va='center',
                fontsize=12, weight='bold', color='white', zorder=5)
        if cspace:  # where the robot's centre cannot go: the obstacle grown by its radius
            ax.add_patch(Rectangle((a - r, b - r), c - a + 2 * r, d - b + 2 * r, fill=False,
                                   ec='0.3', lw=0.8, ls=':', zorder=3))
    for patch in world.slip_patches:
        (a, b), (c, d) = patch.rect.lower, patch.rect.upper
        ax.add_patch(Rectangle((a, b), c - a, d - b, fc='#f0e442', alpha=0.25, ec='#b8a000',
                               lw=0.8, zorder=2))
        ax.text(a + 0.1, d - 0.1, patch.name, ha='left', va='top', fontsize=8,
                color='#806f00', zorder=5)


def _draw_partition(ax, snap: Snapshot, world, sensors: Sequence[str],
                    extra: dict[str, str], used: dict[str, str]) -> None:
    from matplotlib.patches import Rectangle
    xi, yi = position_axes(world)
    shown = (sensors[xi], sensors[yi])  # more sensors: boxes and behaviours projected on x, y
    room_lo, room_hi = world.room.lower, world.room.upper
    if snap.known_lower is not None:
        k_lo = (snap.known_lower[xi], snap.known_lower[yi])
        k_hi = (snap.known_upper[xi], snap.known_upper[yi])
    else:
        k_lo, k_hi = room_lo, room_hi
    for region in snap.regions:
        lo = [region.box.lower[xi], region.box.lower[yi]]
        hi = [region.box.upper[xi], region.box.upper[yi]]
        lo = [max(v, k) for v, k in zip(lo, k_lo)]
        hi = [min(v, k) for v, k in zip(hi, k_hi)]
        if lo[0] > hi[0] or lo[1] > hi[1]:
            continue
        label = behaviour_label(_on_plane(region.behaviour, xi, yi), shown)
        colour = _colour(label, extra)
        used[label] = colour
        ax.add_patch(Rectangle(lo, hi[0] - lo[0], hi[1] - lo[1], fc=colour, alpha=0.28,
                               ec=colour, lw=1.2, zorder=1))
        if region.marked_incorrect:
            ax.add_patch(Rectangle(lo, hi[0] - lo[0], hi[1] - lo[1], fill=False, ec='black',
                                   lw=0.6, ls='--', zorder=1))
    # the data points: '+' where the action had its nominal effect, 'o' where it had another
    if len(snap.configs):
        labels = [behaviour_label(_on_plane(b, xi, yi), shown)
                  for b in snap.behaviours.tolist()]
        dense = len(labels) > 1000  # thousands of data: small faint marks, regions stay visible
        for label in sorted(set(labels)):
            idx = [i for i, lab in enumerate(labels) if lab == label]
            colour = _colour(label, extra)
            used[label] = colour
            if label == 'no change':
                ax.scatter(snap.configs[idx, xi], snap.configs[idx, yi], s=5 if dense else 9,
                           marker='o', c=colour, edgecolors='none', zorder=6)
            else:
                ax.scatter(snap.configs[idx, xi], snap.configs[idx, yi], s=4 if dense else 14,
                           marker='+', c=colour, lw=0.5 if dense else 0.9,
                           alpha=0.45 if dense else 1.0, zorder=6)
    if snap.known_lower is not None:
        ax.add_patch(Rectangle(k_lo, k_hi[0] - k_lo[0], k_hi[1] - k_lo[1], fill=False,
                               ec='black', lw=2.0, ls='--', zorder=7))
    _draw_world(ax, world)
    pad = 0.3
    ax.set_xlim(room_lo[0] - pad, room_hi[0] + pad)
    ax.set_ylim(room_lo[1] - pad, room_hi[1] + pad)
    ax.set_aspect('equal')
    ax.set_xlabel(f'{sensors[xi]} (m)')
    ax.set_ylabel(f'{sensors[yi]} (m)')


def _projection_note(sensors: Sequence[str]) -> str:
    if len(sensors) <= 2:
        return ''
    return (f'\nprojected on the position sensors ({len(sensors)} sensors; colours: the '
            'behaviour of x and y)')


def _partition_legend(fig, used: dict[str, str], *, ncol: int = 4) -> float:
    """The legends below the panels; returns the share of the figure height they take."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    behaviours = [Patch(fc=c, ec=c, alpha=0.5, label=lab) for lab, c in sorted(used.items())]
    other = [Line2D([], [], ls='--', lw=2.0, c='black', label='sensor extremes known'),
             Patch(fc='0.55', ec='black', hatch='//', label='obstacle'),
             Line2D([], [], ls=':', c='0.3', label='obstacle grown by robot radius'),
             Line2D([], [], marker='+', ls='', c='0.2', label='datum where the robot moved'),
             Line2D([], [], marker='o', ls='', c=COLOURS['no change'], ms=4,
                    label='datum where it did not')]
    columns = max(1, min(len(behaviours), ncol))
    fig.legend(handles=behaviours, loc='lower left', bbox_to_anchor=(0.02, 0.0),
               ncol=columns, frameon=True, title='behaviour (colour of regions and data)',
               title_fontsize=9)
    fig.legend(handles=other, loc='lower right', bbox_to_anchor=(0.98, 0.0), ncol=2,
               frameon=False)
    rows = max(math.ceil(len(behaviours) / columns) + 1, 3)
    return min(0.4, (0.25 + 0.2 * rows) / fig.get_figheight())


def figure_sequence(path: Path, replay_: Replay, world, sensors: Sequence[str],
                    action: str = 'move_right', steps: Sequence[int] = SNAPSHOT_STEPS,
                    later: Sequence[int] = LATER_STEPS) -> None:
    """The paper's figure: one action's partition at steps 25..200; below, later and the end."""
    plt = _plt()
    first = [s for s in steps if s in replay_.snapshots and s < replay_.end_step]
    second = [s for s in later if s in replay_.snapshots and s < replay_.end_step]
    second.append(replay_.end_step)
    rows = [r for r in (first, second) if r]
    cols = max(len(r) for r in rows)
    fig, axes = plt.subplots(len(rows), cols, figsize=(4.2 * cols, 4.9 * len(rows) + 0.9),
                             squeeze=False)
    extra: dict[str, str] = {}
    used: dict[str, str] = {}
    for row, shown in zip(axes, rows):
        for ax, step in zip(row, shown):
            snap = replay_.snapshots[step][action]
            _draw_partition(ax, snap, world, sensors, extra, used)
            when = 'at the end' if step == replay_.end_step else f'after {step} steps'
            ax.set_title(f'{action} {when}\n{_count(len(snap.regions), "region")}, '
                         f'{_count(len(snap.configs), "datum", "data")}')
        for ax in row[len(shown):]:
            ax.set_visible(False)
    fig.suptitle(f'Characteristic regions of {action} as GINKO wanders (paper, section 5: '
                 'top row); below: later and at the end' + _projection_note(sensors),
                 fontsize=12)
    bottom = _partition_legend(fig, used, ncol=4)
    fig.tight_layout(rect=(0, bottom, 1, 0.96), h_pad=2.0)
    fig.savefig(path)
    plt.close(fig)


def figure_final(path: Path, replay_: Replay, world, sensors: Sequence[str]) -> None:
    """Every action's partition at the end of the run."""
    plt = _plt()
    actions = replay_.actions
    cols = 2 if len(actions) > 1 else 1
    rows = math.ceil(len(actions) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 6.4 * rows + 0.9),
                             squeeze=False)
    extra: dict[str, str] = {}
    used: dict[str, str] = {}
    snaps = replay_.snapshots[replay_.end_step]
    for ax, action in zip(axes.flat, actions):
        _draw_partition(ax, snaps[action], world, sensors, extra, used)
        ax.set_title(f'{action}: {_count(len(snaps[action].regions), "region")}')
    for ax in list(axes.flat)[len(actions):]:
        ax.set_visible(False)
    fig.suptitle(f'Every action\'s characteristic regions after {replay_.end_step} steps'
                 + _projection_note(sensors), fontsize=12)
    bottom = _partition_legend(fig, used, ncol=3)
    fig.tight_layout(rect=(0, bottom, 1, 0.97), h_pad=3.5)
    fig.savefig(path)
    plt.close(fig)


def figure_rate(path: Path, analysis, per_run: Sequence[Any], *, what: str,
                floor: Optional[float] = None) -> None:
    """Pooled event rate per doubling window on a log axis, with the fitted decay."""
    plt = _plt()
    w = analysis.windows
    fit = analysis.fit
    fig, ax = plt.subplots(figsize=(9, 5.2))
    start = np.asarray(w.start, dtype=float)
    end = np.asarray(w.end, dtype=float)
    rate = np.asarray(w.rate)
    exposure = np.asarray(w.exposure, dtype=float)
    mid = 0.5 * (start + end)
    for k, wr in enumerate(per_run):
        r = np.asarray(wr.rate)
        nz = r > 0
        ax.scatter(mid[nz], r[nz], s=12, color='0.6', alpha=0.6, zorder=2,
                   label='one seed' if k == 0 and len(per_run) > 1 else None)
    nz = rate > 0
    ax.hlines(rate[nz], start[nz], end[nz], color='#1f77b4', lw=2.5, zorder=3,
              label=f'pooled rate per window ({w.series} seed{"s" if w.series > 1 else ""})')
    ax.scatter(mid[nz], rate[nz], color='#1f77b4', s=25, zorder=4)
    if (~nz).any():
        bound = 3.0 / exposure[~nz]  # the 95 % upper bound of a rate with no event
        ax.scatter(mid[~nz], bound, marker='v', s=40, facecolors='none', edgecolors='#1f77b4',
                   zorder=4, label='no event: 95 % upper bound (3 / steps)')
    t = np.linspace(0, w.length, 400)
    if math.isfinite(fit.decay_rate):
        lo, hi = fit.ci95
        ci = (f'[{lo:.2e}, {hi:.2e}]' if math.isfinite(lo) and math.isfinite(hi) else
              f'[{lo:.2e}, {hi:.2g}]')
        ax.plot(t, fit.rate(t), color='#d62728', lw=2, zorder=5,
                label=(f'fit a exp(-b t): b = {fit.decay_rate:.2e}/step, 95 % CI {ci}; '
                       f'half-life {fit.half_life:.0f} steps'))
    if fit.events:
        ax.axhline(fit.constant_rate, color='0.3', ls='--', lw=1, zorder=1,
                   label=f'constant rate {fit.constant_rate:.2e} (LR test p = '
                         f'{fit.p_value:.1e})')
    if floor is not None:
        ax.axhline(floor, color='#2ca02c', ls='-.', lw=1.5,
                   label=f'noise floor {floor:.3f} (best any model can do)')
    ax.set_yscale('log')
    positive = np.concatenate([rate[nz], [fit.constant_rate] if fit.events else [],
                               3.0 / exposure[~nz]])
    if positive.size:
        ax.set_ylim(max(positive.min() / 3.0, 1e-6), min(max(positive.max() * 3.0, 1e-3), 2.0))
    ax.set_xlim(0, w.length)
    ax.set_xlabel('step (experiences learned)')
    ax.set_ylabel(f'{what} rate (events per step, log)')
    ax.set_title(f'{what.capitalize()} rate over the run, in windows that double in length '
                 f'({fit.events} events)')
    ax.grid(True, which='both', alpha=0.25)
    ax.legend(loc='upper right', framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def figure_regions(path: Path, replays: Sequence[Replay], lengths: Sequence[int],
                   sensors: Sequence[str]) -> None:
    """Number of characteristic regions per action over the run (mean over seeds)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5.2))
    actions = replays[0].actions
    n = min(r.region_counts.shape[0] for r in replays)
    steps = np.arange(n)
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for j, action in enumerate(actions):
        stack = np.stack([r.region_counts[:n, j] for r in replays])
        if len(replays) > 1:
            for row in stack:
                ax.plot(steps, row, color=colours[j % len(colours)], lw=0.6, alpha=0.3)
        ax.plot(steps, stack.mean(axis=0), color=colours[j % len(colours)], lw=2,
                label=f'{action}: {stack[:, -1].mean():.1f} at the end')
    total = np.stack([r.region_counts[:n].sum(axis=1) for r in replays]).mean(axis=0)
    ax.plot(steps, total, color='black', lw=2, ls='--', label=f'all actions: {total[-1]:.1f}')
    wander = min(lengths)
    if wander < n - 1:
        ax.axvline(wander, color='0.4', ls=':', label='end of the wander (navigation after)')
    ax.set_xscale('symlog', linthresh=100)
    ax.set_xlim(0, max(n - 1, 1))
    ax.set_xlabel('step (experiences learned; linear to 100, then log)')
    ax.set_ylabel('characteristic regions' + (' (mean over seeds)' if len(replays) > 1
                                                else ''))
    ax.set_title('Number of characteristic regions per action over the run')
    ax.grid(True, which='both', alpha=0.25)
    ax.legend(loc='upper left')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def figure_planning(path: Path, world, initial: Sequence[TaskCheck],
                    learned: Sequence[TaskCheck], rates: dict[str, Optional[float]], *,
                    learned_title: str = 'learned model') -> None:
    """The tasks executed offline on the initial and the learned model, and success rates."""
    from matplotlib.patches import Rectangle
    plt = _plt()
    fig = plt.figure(figsize=(16, 6.0))
    grid = fig.add_gridspec(1, 3, width_ratios=(1, 1, 0.8))
    xi, yi = position_axes(world)
    for k, (checks, title) in enumerate(((initial, 'initial model (before learning)'),
                                         (learned, learned_title))):
        ax = fig.add_subplot(grid[0, k])
        _draw_world(ax, world, cspace=False)
        cmap = plt.get_cmap('tab10')
        for i, c in enumerate(checks):
            colour = cmap(i % 10)
            glo = (c.goal_lower[xi] if len(c.goal_lower) > 2 else c.goal_lower[0],
                   c.goal_lower[yi] if len(c.goal_lower) > 2 else c.goal_lower[1])
            ghi = (c.goal_upper[xi] if len(c.goal_upper) > 2 else c.goal_upper[0],
                   c.goal_upper[yi] if len(c.goal_upper) > 2 else c.goal_upper[1])
            ax.add_patch(Rectangle(glo, ghi[0] - glo[0], ghi[1] - glo[1], fill=False,
                                   ec=colour, lw=1.2, zorder=2))
            if c.path:
                p = np.asarray(c.path)
                ax.plot(p[:, 0], p[:, 1], color=colour, lw=1.6, alpha=0.9, zorder=6,
                        ls='-' if c.success else '--')
                ax.plot(p[0, 0], p[0, 1], 'o', color=colour, ms=5, zorder=7)
                ax.plot(p[-1, 0], p[-1, 1], '*' if c.success else 'X', color=colour,
                        ms=11 if c.success else 9, mec='black', mew=0.6, zorder=8)
        ok = sum(c.success for c in checks)
        ax.set_title(f'{title}\n{ok} of {len(checks)} tasks reached')
        (x0, y0), (x1, y1) = world.room.lower, world.room.upper
        ax.set_xlim(x0 - 0.3, x1 + 0.3)
        ax.set_ylim(y0 - 0.3, y1 + 0.3)
        ax.set_aspect('equal')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], marker='o', ls='', c='0.3', label='start'),
               Line2D([], [], marker='*', ls='-', c='0.3', ms=10, label='reached the goal'),
               Line2D([], [], marker='X', ls='--', c='0.3', label='failed (stopped here)'),
               Rectangle((0, 0), 1, 1, fill=False, ec='0.3', label='goal region')]
    fig.legend(handles=handles, loc='lower center', ncol=4, frameon=False)
    ax = fig.add_subplot(grid[0, 2])
    names = list(rates)
    values = [rates[n] if rates[n] is not None else 0.0 for n in names]
    bars = ax.bar(range(len(names)), [100 * v for v in values],
                  color=['#d62728', '#1f77b4', '#17becf', '#2ca02c'][:len(names)])
    for b, n in zip(bars, names):
        v = rates[n]
        ax.text(b.get_x() + b.get_width() / 2, b.get_height() + 1.5,
                'n/a' if v is None else f'{100 * v:.0f} %', ha='center')
    ax.axhline(100 * ACCEPT_NAV, color='0.3', ls='--', lw=1, label='95 % (acceptance)')
    ax.set_xticks(range(len(names)), [n.replace(' ', '\n', 1) for n in names])
    ax.set_ylim(0, 110)
    ax.set_ylabel('navigation tasks reached (%)')
    ax.set_title('tasks reached, pooled over seeds')
    ax.legend(loc='upper left', fontsize=8)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    fig.savefig(path)
    plt.close(fig)


# ------------------------------------------------------------------------------------ report


def _rate_json(analysis) -> dict:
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


def _fmt(v: Optional[float], spec: str = '.4f') -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return 'n/a'
    return format(v, spec)


def _pct(v: Optional[float]) -> str:
    return 'n/a' if v is None else f'{100 * v:.1f} %'


def write_report(run_dirs: Sequence[Path], out: Optional[Path] = None, *, plans: bool = True,
                 say: Callable[[str], None] = print) -> Path:
    """Report one run or pool several (seeds); return the path of report.md.

    Raises:
        CommandError: a run that cannot be read or learned again.
    """
    from ginko_learner.analysis import analyse_rate, event_flags, window_counts
    from ginko_learner.errors import GinkoError
    from ginko_sim.errors import GinkoSimError
    from ginko_sim.world import load_world
    started = time.monotonic()
    if not run_dirs:
        raise CommandError('no run to report')
    runs: list[Run] = [load_run(Path(p)) for p in run_dirs]
    out = Path(out).resolve() if out is not None else _default_out(run_dirs)
    if out.exists() and not out.is_dir():
        raise CommandError(f'--out {out} exists and is not a folder')
    out.mkdir(parents=True, exist_ok=True)
    for name in (*FIGURES, 'report.json', 'report.md'):  # never write through a planted link
        if (out / name).is_symlink():
            raise CommandError(f'refusing to write {out / name}: it is a symbolic link')
    worlds = {r.world for r in runs}
    if len(worlds) > 1:
        raise CommandError(f'the runs are of different worlds {sorted(worlds)}: report them '
                           'separately')
    try:
        world = load_world(runs[0].world)
    except GinkoSimError as err:
        raise CommandError(f'world {runs[0].world!r}: {err}') from err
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
    per_mis = [window_counts(f) for f in mis_runs]
    per_rep = [window_counts(f) for f in rep_runs]
    seeds = [r.seed for r in runs]
    floors = []
    dead_band = replays[0].memory.dead_band
    if world.has_noise or world.slip_patches:
        for r in runs:
            value = noise_floor(r, dead_band, limit=mis.last_steps)
            if value is not None:
                floors.append(value)
    floor = float(np.mean(floors)) if floors else None

    final_counts = {a: float(np.mean([p.region_counts[-1, j] for p in replays]))
                    for j, a in enumerate(replays[0].actions)}
    regions_final = float(sum(final_counts.values()))
    regions_initial = float(np.mean([p.region_counts[0].sum() for p in replays]))
    regions_wander_end = float(np.mean([p.region_counts[min(n, p.region_counts.shape[0] - 1)]
                                        .sum() for p in replays]))

    # planning
    planning: dict[str, Any] = {}
    first_initial: list[TaskCheck] = []
    first_learned: list[TaskCheck] = []
    first_navigated: list[TaskCheck] = []
    live_tasks = [t for r in runs for t in ((r.summary or {}).get('tasks') or [])]
    if plans:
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
                    checks = check_tasks(model, r.world, tasks, seed=r.sim_seed, cost=cost,
                                         reactive=reactive)
                    groups[key].extend(checks)
                    if k == 0 and key == 'initial_reactive':
                        first_initial = checks
                    if k == 0 and key == 'learned_reactive':
                        first_learned = checks
            say('navigating the tasks offline with learning on (the planner\'s loop) ...')
            navigated: list[TaskCheck] = []
            for k, (r, p) in enumerate(zip(runs, replays)):
                checks = navigate_tasks(p.memory, r.world, task_list(r), seed=r.sim_seed)
                if checks is None:
                    break
                navigated.extend(checks)
                if k == 0:
                    first_navigated[:] = checks
            planning = {key: task_summary(v) for key, v in groups.items()}
            if navigated:
                planning['learned_navigator'] = task_summary(navigated)
            planning['tasks'] = [c.as_dict() for c in groups['learned_reactive']]
        except (CommandError, GinkoError) as err:
            say(f'offline plan check skipped: {err}')
            planning = {'skipped': str(err)}
    if live_tasks:
        ok = sum(bool(t.get('success')) for t in live_tasks)
        planning['live'] = {
            'tasks': len(live_tasks), 'succeeded': ok, 'success_rate': ok / len(live_tasks),
            'mean_steps_taken': float(np.mean([t.get('steps_taken', 0) for t in live_tasks])),
            'patch_plans': int(sum(t.get('patch_plans', 0) for t in live_tasks)),
            'replans': int(sum(t.get('replans', 0) for t in live_tasks))}
    nav_initial = (planning.get('initial_reactive') or {}).get('success_rate')
    nav_offline = (planning.get('learned_reactive') or {}).get('success_rate')
    nav_navigator = (planning.get('learned_navigator') or {}).get('success_rate')
    nav_live = (planning.get('live') or {}).get('success_rate')
    nav_learned, nav_source = next(
        ((v, src) for v, src in ((nav_live, 'live'), (nav_navigator, 'navigator'),
                                 (nav_offline, 'offline')) if v is not None), (None, None))

    # figures
    say('drawing figures ...')
    figure_sequence(out / FIGURES[0], replays[0], world, sensors)
    figure_final(out / FIGURES[1], replays[0], world, sensors)
    figure_rate(out / FIGURES[2], mis, per_mis, what='misclassification', floor=floor)
    figure_rate(out / FIGURES[3], rep, per_rep, what='repartition')
    figure_regions(out / FIGURES[4], replays, lengths, sensors)
    made = list(FIGURES[:5])
    if first_initial or first_learned:
        rates = {'initial model (fixed)': nav_initial, 'learned model (fixed)': nav_offline}
        if nav_navigator is not None:
            rates['learned, learning on'] = nav_navigator
        if nav_live is not None:
            rates['learned, live run'] = nav_live
        figure_planning(out / FIGURES[5], world, first_initial,
                        first_navigated or first_learned, rates,
                        learned_title=('learned model, learning on' if first_navigated
                                       else 'learned model (fixed)'))
        made.append(FIGURES[5])

    data = {
        'runs': [str(r.folder) for r in runs], 'world': world.name, 'seeds': seeds,
        'steps_analysed': n, 'experiences': [len(p.observations) for p in replays],
        'source': [r.source for r in runs], 'offline': [r.offline for r in runs],
        'parameters_source': [r.parameters_source for r in runs],
        'learner': {k: v for k, v in runs[0].parameters.items() if k != 'initial_model'},
        'misclassification_first_1000': mis.first_rate,
        'misclassification_last_5000': mis.last_rate,
        'first_window_steps': mis.first_steps, 'last_window_steps': mis.last_steps,
        'misclassification_fall': finite(mis.fall),
        'decay_rate': finite(mis.fit.decay_rate),
        'decay_rate_ci95': [finite(mis.fit.ci95[0]), finite(mis.fit.ci95[1])],
        'decay_p_value': finite(mis.fit.p_value),
        'repartition_decay_rate': finite(rep.fit.decay_rate),
        'repartition_decay_p_value': finite(rep.fit.p_value),
        'regions_initial': regions_initial, 'regions_after_wander': regions_wander_end,
        'regions_final': regions_final, 'regions_final_per_action': final_counts,
        'nav_success_learned': nav_learned, 'nav_success_learned_source': nav_source,
        'nav_success_learned_offline': nav_offline,
        'nav_success_learned_navigator': nav_navigator,
        'nav_success_learned_live': nav_live, 'nav_success_initial': nav_initial,
        'noise_floor': floor,
        'misclassification': _rate_json(mis), 'repartition': _rate_json(rep),
        'planning': planning, 'learn_seconds': [round(p.learn_seconds, 3) for p in replays],
        'figures': made,
    }
    data['acceptance'] = acceptance(data, world)
    (out / 'report.json').write_text(json.dumps(json_safe(data), indent=2, allow_nan=False)
                                     + '\n')
    md = render_markdown(data, mis, rep, runs, world)
    path = out / 'report.md'
    path.write_text(md)
    say(f'report of {len(runs)} run(s) in {time.monotonic() - started:.1f} s: {out}')
    return path


def acceptance(data: dict, world) -> dict:
    """Issue 7's acceptance criteria, each with its measured value and verdict."""
    fall = data['misclassification_fall']
    first, last = data['misclassification_first_1000'], data['misclassification_last_5000']
    out: dict[str, Any] = {
        'rate_falls_10x': {'value': fall if fall is not None else ('inf' if last == 0 and
                                                                   first > 0 else None),
                           'pass': bool(first > 0 and (last == 0 or first / last >= ACCEPT_FALL))},
        'decay_positive_p_below_0.01': {
            'value': [data['decay_rate'], data['decay_p_value']],
            'pass': bool(data['misclassification']['events'] > 0
                         and (data['decay_rate'] is None or data['decay_rate'] > 0)
                         and not (data['decay_rate'] is None
                                  and not data['misclassification']['decay_rate_unbounded'])
                         and data['decay_p_value'] is not None
                         and data['decay_p_value'] < ACCEPT_P)},
        'regions_grow': {'value': [data['regions_initial'], data['regions_final']],
                         'pass': data['regions_final'] > data['regions_initial']},
    }
    if data['nav_success_learned'] is not None:
        out['nav_learned_at_least_95'] = {'value': data['nav_success_learned'],
                                          'pass': data['nav_success_learned'] >= ACCEPT_NAV}
    if data['nav_success_initial'] is not None:
        out['nav_initial_fails_most'] = {'value': data['nav_success_initial'],
                                         'pass': data['nav_success_initial'] < 0.5}
    if data['noise_floor'] is not None:
        gap = last - data['noise_floor']
        out['near_noise_floor'] = {'value': [last, data['noise_floor']],
                                   'pass': gap <= NOISE_TOLERANCE}
    if data['noise_floor'] is not None:  # issue 7 asks the 10x fall and the test of exact worlds
        for key in ('rate_falls_10x', 'decay_positive_p_below_0.01'):
            out[key]['applies'] = False
    paper_setting = (world.name == 'default' and len(data['seeds']) >= 5
                     and data['steps_analysed'] >= 20000)
    out['paper_setting'] = paper_setting
    return out


def render_markdown(data: dict, mis, rep, runs: Sequence[Run], world) -> str:
    """report.md: verdicts first, then the method, figures and tables."""
    acc = data['acceptance']
    seeds = data['seeds']
    n = data['steps_analysed']
    lines = [f'# GINKO experiment report: {world.name} world, {len(seeds)} seed(s), '
             f'{n} wander steps each', '']
    lines += [f'Runs: {", ".join(f"`{r.folder}`" for r in runs)}. Seeds: {seeds}. '
              f'Experiences read from the {", ".join(sorted(set(data["source"])))}; learner '
              f'parameters from {", ".join(sorted(set(data["parameters_source"])))}: '
              + ', '.join(f'{k}={v}' for k, v in data['learner'].items()
                          if k in ('repartitioning', 'consistency', 'boundary', 'dead_band',
                                   'passive_interval')) + '.', '']
    if any(data['offline']):
        lines += ['> Offline runs (`bench/experiment.py`): the pure simulator driven by the '
                  'explorer\'s seeded `Wanderer`, as `explorer_node` drives `sim_node`, without '
                  'the ROS graph; the learning is the same `RegionMemory`.', '']
    if not acc['paper_setting']:
        lines += ['> Not the acceptance setting of issue 7 (default world, 5 seeds of 20,000 '
                  'steps): the verdicts below are for this run only.', '']

    def verdict(key: str) -> str:
        entry = acc.get(key, {})
        if entry.get('applies') is False:
            return ('PASS' if entry.get('pass') else 'not met') + ' (asked of the exact world)'
        return 'PASS' if entry.get('pass') else 'FAIL'

    fit = mis.fit
    lo, hi = fit.ci95
    lines += ['## Acceptance', '', '| criterion | measured | verdict |', '|---|---|---|']
    fall = data['misclassification_fall']
    times = 'inf' if fall is None and mis.last_rate == 0 else _fmt(fall, '.1f')
    lines.append(
        f'| misclassification rate falls >= 10x from the first {data["first_window_steps"]} '
        f'to the last {data["last_window_steps"]} steps (pooled) | {_fmt(mis.first_rate)} -> '
        f'{_fmt(mis.last_rate)} ({times}x) | {verdict("rate_falls_10x")} |')
    lines.append(
        f'| fitted decay rate b > 0 with p < 0.01 against a constant rate | b = '
        f'{_fmt(fit.decay_rate, ".3e")}/step (95 % CI {_fmt(lo, ".3e")} .. {_fmt(hi, ".3e")}), '
        f'p = {_fmt(fit.p_value, ".2e")} | {verdict("decay_positive_p_below_0.01")} |')
    lines.append(f'| the region count grows | {data["regions_initial"]:.0f} -> '
                 f'{data["regions_final"]:.1f} (mean over seeds) | {verdict("regions_grow")} |')
    if 'nav_learned_at_least_95' in acc:
        src = {'live': 'live run', 'navigator': 'offline, navigation loop learning on',
               'offline': 'offline, fixed model'}[data['nav_success_learned_source']]
        lines.append(f'| after learning, >= 95 % of the navigation tasks succeed ({src}) | '
                     f'{_pct(data["nav_success_learned"])} | '
                     f'{verdict("nav_learned_at_least_95")} |')
    if 'nav_initial_fails_most' in acc:
        lines.append(f'| with the initial model most tasks fail (offline check) | '
                     f'{_pct(data["nav_success_initial"])} succeed | '
                     f'{verdict("nav_initial_fails_most")} |')
    if 'near_noise_floor' in acc:
        lines.append(f'| noisy world: late rate within {NOISE_TOLERANCE:.2f} of the noise floor '
                     f'| {_fmt(mis.last_rate)} vs floor {_fmt(data["noise_floor"])} | '
                     f'{verdict("near_noise_floor")} |')
    lines += ['']
    lines += ['## Method', '',
              'Every run\'s experiences are learned again, in order, by a fresh `RegionMemory` '
              'with the run\'s learner parameters; a step is a *misclassification* when the '
              'behaviour predicted by the region containing the configuration, before learning '
              'from the step, differs from the one observed; a *repartition* step is one after '
              'which some region was repartitioned. Only the wander\'s steps are analysed (the '
              'navigation tasks after it are excluded); runs are cut to the shortest.', '',
              'Events are counted in windows that double in length, [0, 25), [25, 50), '
              '[50, 100), ... (the last one cut at the end), summed over seeds. The rate '
              'lambda(t) = a exp(-b t) is fitted by Poisson maximum likelihood on these counts, '
              'each window\'s expected count being the rate integrated over the window times the '
              'number of seeds; the 95 % interval of b is the profile-likelihood interval and '
              'the test against a constant rate (b = 0) is the likelihood-ratio test, p from '
              'the chi-square distribution with 1 dof. (No R^2: it means nothing on sparse '
              'counts.)', '']
    if data['noise_floor'] is not None:
        lines += [f'The noise floor ({_fmt(data["noise_floor"])}) is the Bayes error over the '
                  f'last {data["last_window_steps"]} steps: from each recorded configuration the '
                  'exact world (no noise, no slip) gives each sensor\'s true change; the '
                  'world\'s sensor noise and, in slip patches, its random progress and drift '
                  'give the probability of each behaviour under the learner\'s dead band, and '
                  'the floor is the mean probability that the observed behaviour is not the '
                  'most probable one. No model can do better on average.', '']
    lines += ['## The paper\'s figure: move_right partitions at steps 25, 50, 100, 200', '',
              f'Seed {seeds[0]}; below them the same at steps 500, 1000, 5000 and at the end of '
              'the run. Regions are coloured by behaviour and drawn up to the sensor '
              'extremes known to the robot (dashed outer rectangle); the actual regions extend '
              'to infinity beyond it. `+`: data where the action moved the robot, dots: where it '
              'did not.', '', f'![partitions]({FIGURES[0]})', '',
              '## Every action at the end', '', f'![final partitions]({FIGURES[1]})', '',
              '## Misclassification rate', '', f'![misclassification]({FIGURES[2]})', '']
    lines += _window_table(mis)
    shape = ('the windows agree with an exponential shape'
             if fit.deviance_p_value >= 0.01 else
             'the exponential *shape* is rejected (the fall is faster early and slower late '
             'than one exponential): read b as the average decay over the run')
    lines += ['', f'Decay rate b = {_fmt(fit.decay_rate, ".3e")} per step (95 % CI '
              f'{_fmt(lo, ".3e")} .. {_fmt(hi, ".3e")}), half-life '
              f'{_fmt(fit.half_life, ".0f")} steps; likelihood ratio against a constant rate '
              f'{_fmt(fit.lr_statistic, ".1f")}, p = {_fmt(fit.p_value, ".2e")}. Goodness of '
              f'fit: deviance {_fmt(fit.deviance, ".1f")} on {fit.deviance_dof} dof, p = '
              f'{_fmt(fit.deviance_p_value, ".2e")}: {shape}. Per seed (first -> last rate): '
              + ', '.join(f'{a:.4f} -> {b:.4f}' for a, b in mis.per_run) + '.', '']
    rfit = rep.fit
    same = mis.windows.count == rep.windows.count
    lines += ['## Repartition frequency', '', f'![repartition]({FIGURES[3]})', '']
    if same:
        lines += ['With active consistency checking every misclassification repartitions its '
                  'region at once, so this series is the misclassification series.', '']
    lines += [
              f'Decay rate b = {_fmt(rfit.decay_rate, ".3e")} per step (95 % CI '
              f'{_fmt(rfit.ci95[0], ".3e")} .. {_fmt(rfit.ci95[1], ".3e")}), p = '
              f'{_fmt(rfit.p_value, ".2e")}; first -> last rate {_fmt(rep.first_rate)} -> '
              f'{_fmt(rep.last_rate)}.', '']
    lines += ['## Characteristic regions', '', f'![regions]({FIGURES[4]})', '',
              '| action | regions at the end (mean over seeds) |', '|---|---|']
    lines += [f'| {a} | {v:.1f} |' for a, v in data['regions_final_per_action'].items()]
    lines += [f'| all | {data["regions_final"]:.1f} (after the wander: '
              f'{data["regions_after_wander"]:.1f}) |', '']
    planning = data['planning']
    lines += ['## Planning', '']
    if 'skipped' in planning:
        lines += [f'Offline plan check skipped: {planning["skipped"]}', '']
    if 'initial_simple' in planning:
        lines += ['Offline check: each task is planned with OQBs on a fixed model, from the '
                  'centre of the previous task\'s goal (the first from the world\'s start), and '
                  'each plan step\'s action is executed in the pure simulator until its next '
                  'region is entered. *Simple*: a step that leaves its OQB or stops making '
                  'progress fails the task; *reactive*: a patch plan to the step\'s next region '
                  'replaces it (at most 5). The model stays as the wander left it. *Navigation '
                  'loop*: `ginko_planner.navigation.Navigator`, what the planner node runs '
                  '(plans, reactive monitor, relearning, exploration when stuck), on a copy of '
                  'the learned memory that learns every step, carried from task to task. The '
                  'tasks are the run\'s navigation tasks plus ten detours around obstacle A or '
                  'B.', '',
                  f'![planning]({FIGURES[5]})', '',
                  '| model, monitor, cost | tasks | reached | success | plan steps | expected '
                  'action steps | action steps (reached) | patch plans |',
                  '|---|---|---|---|---|---|---|---|']
        for key, name in (('initial_simple', 'initial, simple, steps'),
                          ('initial_reactive', 'initial, reactive, steps'),
                          ('learned_simple', 'learned, simple, steps'),
                          ('learned_reactive', 'learned, reactive, steps'),
                          ('learned_expected_steps', 'learned, reactive, expected_steps'),
                          ('learned_navigator', 'learned, navigation loop learning on, '
                                                'steps')):
            if key not in planning:
                continue
            s = planning[key]
            lines.append(f'| {name} | {s["tasks"]} | {s["succeeded"]} | '
                         f'{_pct(s["success_rate"])} | {_fmt(s["mean_plan_steps"], ".1f")} | '
                         f'{_fmt(s["mean_expected_steps"], ".1f")} | '
                         f'{_fmt(s["mean_action_steps_succeeded"], ".1f")} | '
                         f'{s["patch_plans"]} |')
        lines += ['']
    if 'live' in planning:
        s = planning['live']
        lines += [f'Live run (`/ginko/navigate`, learning on): {s["succeeded"]} of {s["tasks"]} '
                  f'tasks reached ({_pct(s["success_rate"])}), {s["mean_steps_taken"]:.1f} '
                  f'steps per task, {s["patch_plans"]} patch plans, {s["replans"]} replans.', '']
    elif 'initial_simple' in planning:
        lines += ['No live navigation tasks in the run (no summary.json tasks): the learned '
                  'success rate above is the offline check.', '']
    return '\n'.join(lines) + '\n'


def _window_table(analysis) -> list[str]:
    w = analysis.windows
    expected = analysis.fit.expected_counts(w)
    lines = ['| window (steps) | events | steps (all seeds) | rate | fitted expected events |',
             '|---|---|---|---|---|']
    for s, e, c, x, r, m in zip(w.start, w.end, w.count, w.exposure, w.rate, expected):
        lines.append(f'| [{s}, {e}) | {c} | {x} | {r:.5f} | {_fmt(float(m), ".1f")} |')
    return lines
