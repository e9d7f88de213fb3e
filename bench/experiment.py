#!/usr/bin/env python3
"""The paper's experiment offline: wander runs made in-process, then `scripts/ginko report`.

No ROS graph: the pure simulator (``ginko_sim.physics.Simulator``) is driven by the explorer's
``Wanderer`` (random actions held 1..max_hold steps, seeded) exactly as ``explorer_node`` drives
``sim_node``, and every experience is written to ``<run>/memory/experiences.jsonl`` as the
learner journals it, with a ``session.json`` naming the learner's and simulator's parameters and
a ``summary.json`` (no navigation tasks). The runs are then reported together (seeds pooled), so
the learning figures and the acceptance numbers of issue 7 can be checked in a minute.

Usage, in the project's environment (``eval "$(scripts/ginko env)"``)::

    python bench/experiment.py --steps 20000 --seeds 5 --world default --out runs/offline
    python bench/experiment.py --world noisy --set dead_band=0.05 --out runs/offline-noisy

Prints the report's acceptance lines; the last line is the report.json's headline numbers.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Optional

ROOT = Path(__file__).resolve().parents[1]


def write_offline_run(out: Path, *, world: str = 'default', seed: int = 0, steps: int = 2000,
                      max_hold: int = 10, sim_seed: int = 0,
                      learner: Optional[Mapping[str, Any]] = None) -> Path:
    """Wander ``steps`` steps in the pure simulator and write a run folder like a graph run's."""
    from ginko_learner.experience import Experience
    from ginko_learner.journal import ExperienceJournal
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    try:
        from ginko_monitor.explorer import Wanderer
    except ImportError:  # before the explorer lands: the same wander, inline
        Wanderer = _Wanderer
    out = Path(out).resolve()
    journal_path = out / 'memory' / 'experiences.jsonl'
    if journal_path.exists():
        journal_path.unlink()
    sim = Simulator(load_world(world), seed=sim_seed)
    wanderer = Wanderer(sim.action_names, seed=seed, max_hold=max_hold)
    journal = ExperienceJournal(journal_path)
    before = tuple(sim.readings())
    for step in range(1, steps + 1):
        action = wanderer.next_action()
        sim.step(action)
        after = tuple(sim.readings())
        journal.append(Experience(0, step, action, before, after))
        before = after
    journal.close()
    session = {'domain': None, 'out': str(out), 'params': None, 'offline': True,
               'nodes': {'ginko_learner': {'parameters': dict(learner or {})},
                         'ginko_sim': {'parameters': {'world': world, 'seed': sim_seed}}}}
    (out / 'session.json').write_text(json.dumps(session, indent=2) + '\n')
    summary = {'out': str(out), 'steps': steps, 'seed': seed, 'world': world, 'offline': True,
               'tasks': []}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    return out


class _Wanderer:
    """Stand-in with ``ginko_monitor.explorer.Wanderer``'s documented behaviour."""

    def __init__(self, actions, *, seed: int = 0, max_hold: int = 20) -> None:
        import numpy as np
        self.actions = tuple(actions)
        self.max_hold = max_hold
        self._rng = np.random.default_rng(seed)
        self._current = self.actions[0]
        self._remaining = 0

    def next_action(self) -> str:
        if self._remaining <= 0:
            self._current = self.actions[int(self._rng.integers(len(self.actions)))]
            self._remaining = int(self._rng.integers(1, self.max_hold + 1))
        self._remaining -= 1
        return self._current


def _value(text: str) -> Any:
    import yaml
    return yaml.safe_load(text)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--first-seed', type=int, default=0)
    parser.add_argument('--world', default='default')
    parser.add_argument('--max-hold', type=int, default=10)
    parser.add_argument('--set', action='append', default=[], metavar='PARAM=VALUE',
                        help='a learner parameter, e.g. dead_band=0.05 or boundary=liberal')
    parser.add_argument('--out', type=Path, default=ROOT / 'runs' / 'offline')
    parser.add_argument('--no-report', action='store_true')
    args = parser.parse_args(argv)
    learner = {}
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep:
            parser.error(f'--set needs PARAM=VALUE, got {item!r}')
        learner[key] = _value(value)
    start = time.monotonic()
    runs = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        runs.append(write_offline_run(args.out / f'seed{seed}', world=args.world, seed=seed,
                                      steps=args.steps, max_hold=args.max_hold,
                                      learner=learner))
    print(f'{len(runs)} offline runs of {args.steps} steps in {time.monotonic() - start:.1f} s')
    if args.no_report:
        return 0
    env = dict(os.environ)
    env.setdefault('MPLBACKEND', 'Agg')
    rc = subprocess.call([sys.executable, str(ROOT / 'scripts' / 'ginko'), 'report',
                          *map(str, runs), '--out', str(args.out)], env=env)
    report = args.out / 'report.json'
    if rc == 0 and report.is_file():
        data = json.loads(report.read_text())
        keys = ('seeds', 'misclassification_first_1000', 'misclassification_last_5000',
                'decay_rate', 'decay_rate_ci95', 'decay_p_value', 'regions_final',
                'nav_success_learned', 'nav_success_initial', 'noise_floor')
        print(json.dumps({k: data.get(k) for k in keys}))
    return rc


if __name__ == '__main__':
    sys.exit(main())
