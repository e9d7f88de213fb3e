"""The report's figures: the paper's partition sequence, every action at the end, the event
rates with their fitted decay, the regions over time and the navigation tasks."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ginko_lab.acceptance import ACCEPT_NAV
from ginko_lab.replay import LATER_STEPS, SNAPSHOT_STEPS, Replay, Snapshot
from ginko_lab.tasks import TaskCheck, position_axes
from ginko_learner.behaviour import behaviour_label

__all__ = ['FIGURES', 'figure_final', 'figure_planning', 'figure_rate', 'figure_regions',
           'figure_sequence']

FIGURES = ('partitions_move_right.png', 'partitions_final.png', 'misclassification.png',
           'repartition.png', 'regions.png', 'planning.png')
# Fixed colours per behaviour label, so every figure reads the same.
COLOURS = {'x+': '#1f77b4', 'x-': '#ff7f0e', 'y+': '#2ca02c', 'y-': '#9467bd',
           'no change': '#d62728'}
SPARE_COLOURS = ('#8c564b', '#e377c2', '#bcbd22', '#17becf', '#7f7f7f', '#aec7e8', '#ffbb78',
                 '#98df8a', '#c5b0d5', '#c49c94')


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
    if snap.known_lower is not None and snap.known_upper is not None:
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
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fc=colour, alpha=0.28,
                               ec=colour, lw=1.2, zorder=1))
        if region.marked_incorrect:
            ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False,
                                   ec='black', lw=0.6, ls='--', zorder=1))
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
    values = [0.0 if rate is None else rate for rate in (rates[n] for n in names)]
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
