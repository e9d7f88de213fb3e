"""The paper's experiment in miniature: a 2-DOF robot wanders randomly and learns obstacles."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ginko_learner.initial_model import load_initial_model
from ginko_learner.memory import RegionMemory

CONFIG = Path(__file__).resolve().parents[2] / 'ginko_learner' / 'config'
ROOM = 10.0
OBSTACLES = (((3.0, 0.0), (4.0, 6.0)), ((6.0, 4.0), (7.0, 10.0)))  # A and B of the default world
RADIUS = 0.25
STEP = 0.2
MOVES = {'move_right': (STEP, 0.0), 'move_left': (-STEP, 0.0),
         'move_up': (0.0, STEP), 'move_down': (0.0, -STEP)}


def is_free(x: float, y: float) -> bool:
    """Whether a round robot centred at (x, y) touches neither a wall nor an obstacle."""
    if not (RADIUS <= x <= ROOM - RADIUS and RADIUS <= y <= ROOM - RADIUS):
        return False
    return not any(lx - RADIUS < x < ux + RADIUS and ly - RADIUS < y < uy + RADIUS
                   for (lx, ly), (ux, uy) in OBSTACLES)


def wander(steps: int, seed: int) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Random wander: a random action each step; a move that would collide does nothing."""
    rng = np.random.default_rng(seed)
    names = list(MOVES)
    x, y = 1.0, 1.0
    before, actions, after = [], [], []
    for k in rng.integers(0, len(names), steps):
        dx, dy = MOVES[names[k]]
        nx, ny = (x + dx, y + dy) if is_free(x + dx, y + dy) else (x, y)
        before.append((x, y))
        actions.append(names[k])
        after.append((nx, ny))
        x, y = nx, ny
    return np.array(before), actions, np.array(after)


def test_wandering_robot_misclassifies_far_less_later_and_learns_that_obstacle_a_blocks():
    model = load_initial_model(CONFIG / 'initial_model.yaml')
    steps, early, seeds = 3000, 300, range(4)
    early_errors = late_errors = 0
    for seed in seeds:
        memory = RegionMemory(model.sensors, model)
        before, actions, after = wander(steps, seed)
        misclassified = np.array([memory.observe(b, a, q).misclassified
                                  for b, a, q in zip(before, actions, after)])
        early_errors += int(misclassified[:early].sum())
        late_errors += int(misclassified[steps // 2:].sum())
        if seed == 0:
            blocked = [r for r in memory.regions('move_right') if r.behaviour == (0, 0)]
            # Just left of obstacle A (x in (2.55, 2.75] is blocked) moving right does nothing.
            assert memory.classify('move_right', (2.65, 3.0)).behaviour == (0, 0)
            assert any(2.3 < r.box.lower[0] < 2.75 and r.box.contains((2.65, 3.0))
                       for r in blocked)
            assert memory.classify('move_right', (1.0, 3.0)).behaviour == (1, 0)
            assert memory.n_regions('move_right') > 1
    early_rate = early_errors / (early * len(seeds))
    late_rate = late_errors / (steps // 2 * len(seeds))
    assert early_errors >= 20
    assert late_rate <= early_rate / 5
