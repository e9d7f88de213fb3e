"""Pictures of a relearned memory: each action's regions, with the recorded world's obstacles."""
from __future__ import annotations

import io
from typing import Any, Optional, Sequence

from ginko_lab.bag_columns import OpenBag, read_columns
from ginko_lab.topics import WORLD_MARKERS_TOPIC
from ginko_learner.behaviour import behaviour_label

__all__ = ['Obstacle', 'draw_regions', 'world_obstacles']


Obstacle = tuple[str, float, float, float, float]


def world_obstacles(bag: OpenBag, sensors: Sequence[str],
                    notes: Optional[list[str]] = None) -> Optional[list[Obstacle]]:
    """Obstacles (name, x0, y0, x1, y1) of the recorded world, when its x, y are the sensors.

    The simulator latches its world on /ginko/world_markers (a MarkerArray of CUBE markers in
    namespace ``obstacles``); they are drawn only over position sensors named x and y. The last
    recorded one is decoded with a typestore of its own schema only; when it cannot be, the
    pictures go without obstacles and ``notes`` says why.
    """
    msgtype = bag.topics.get(WORLD_MARKERS_TOPIC)
    if tuple(sensors[:2]) != ('x', 'y') or msgtype is None or msgtype not in bag.schemas:
        return None
    columns = read_columns(bag, [WORLD_MARKERS_TOPIC])
    if columns is not None:
        column = columns.get(WORLD_MARKERS_TOPIC)
        if column is None:
            return None
        data = column.messages[int(column.log_times.argmax())]
    else:
        last = None
        for message in bag.reader.messages(topics=[bag.recorded(WORLD_MARKERS_TOPIC)]):
            last = message
        if last is None:
            return None
        data = last.data
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(bag.schemas[msgtype][1], msgtype))
        decoded: Any = store.deserialize_cdr(data, msgtype)
        markers = decoded.markers
    except Exception as err:  # rosbags' own errors too: then pictures without obstacles
        if notes is not None:
            notes.append(f'world markers not drawn: {type(err).__name__}: {err}')
        return None
    names = {m.id: m.text for m in markers if m.ns == 'obstacle_names'}
    out = []
    for m in markers:
        if m.ns == 'obstacles' and m.type == 1 and m.action == 0:  # CUBE, ADD
            x, y, w, h = m.pose.position.x, m.pose.position.y, m.scale.x, m.scale.y
            out.append((names.get(m.id, str(m.id)), x - w / 2, y - h / 2, x + w / 2, y + h / 2))
    return out


def draw_regions(memory: Any, action: str, obstacles: Any) -> bytes:
    """A PNG of one action's regions over the sensor extremes (first two sensors)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    sensors = memory.sensor_names
    known = memory.known_box()
    lo = list(known.lower) if known else [0.0] * len(sensors)
    hi = list(known.upper) if known else [1.0] * len(sensors)
    two = len(sensors) >= 2
    xlo, xhi = lo[0], hi[0]
    ylo, yhi = (lo[1], hi[1]) if two else (0.0, 1.0)
    regions = memory.regions(action)
    palette = _palette(memory)
    fig = Figure(figsize=(6.4, 5.6), dpi=100)
    ax = fig.subplots()
    seen: dict[tuple[Any, ...], str] = {}
    for r in regions:
        x0, x1 = max(r.box.lower[0], xlo), min(r.box.upper[0], xhi)
        y0, y1 = (max(r.box.lower[1], ylo), min(r.box.upper[1], yhi)) if two else (ylo, yhi)
        colour = palette[r.behaviour]
        ax.add_patch(Rectangle((x0, y0), max(x1 - x0, 0.0), max(y1 - y0, 0.0),
                               facecolor=colour, edgecolor='black', linewidth=0.6,
                               alpha=0.45 if len(sensors) > 2 else 0.8,
                               hatch='//' if r.marked_incorrect else None))
        seen.setdefault(r.behaviour, colour)
    handles = [Patch(facecolor=c, edgecolor='black',
                     label=behaviour_label(b, sensors, constant=True))
               for b, c in sorted(seen.items())]
    if obstacles:
        for name, x0, y0, x1, y1 in obstacles:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor='none',
                                   edgecolor='black', linewidth=1.6, hatch='xx'))
            ax.text((x0 + x1) / 2, (y0 + y1) / 2, name, ha='center', va='center', fontsize=9,
                    fontweight='bold')
        handles.append(Patch(facecolor='none', edgecolor='black', hatch='xx', label='obstacle'))
    if any(r.marked_incorrect for r in regions):
        handles.append(Patch(facecolor='white', edgecolor='black', hatch='//',
                             label='marked incorrect'))
    pad_x = (xhi - xlo) * 0.02 or 0.5
    pad_y = (yhi - ylo) * 0.02 or 0.5
    ax.set_xlim(xlo - pad_x, xhi + pad_x)
    ax.set_ylim(ylo - pad_y, yhi + pad_y)
    ax.set_xlabel(sensors[0])
    ax.set_ylabel(sensors[1] if two else '')
    if tuple(sensors[:2]) == ('x', 'y'):
        ax.set_aspect('equal')
    extra = f', projected on {sensors[0]}, {sensors[1]}' if len(sensors) > 2 else ''
    ax.set_title(f'{action}: {len(regions)} regions, {memory.experiences} experiences{extra}',
                 fontsize=10)
    ax.legend(handles=handles, loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8,
              title='behaviour', title_fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png')
    return buffer.getvalue()


def _palette(memory: Any) -> dict[tuple[Any, ...], Any]:
    """One colour per behaviour, the same in every action's picture."""
    from matplotlib import colormaps

    behaviours = sorted({r.behaviour for r in memory.regions()})
    cmap = colormaps['tab10' if len(behaviours) <= 10 else 'tab20']
    return {b: cmap(i % cmap.N) for i, b in enumerate(behaviours)}
