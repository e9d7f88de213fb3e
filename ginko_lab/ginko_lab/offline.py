"""The paper's experiment offline: a wander run made in-process, without a ROS graph.

The pure simulator (``ginko_sim.physics.Simulator``) is driven by the explorer's ``Wanderer``
(random actions held 1..max_hold steps, seeded) exactly as ``explorer_node`` drives
``sim_node``, and every experience is written to ``<run>/memory/experiences.jsonl`` as the
learner journals it, with a ``session.json`` naming the learner's and simulator's parameters and
a ``summary.json`` (no navigation tasks): a run folder ``ginko_lab.runs`` and the report read
like a graph run's, in seconds instead of a graph's minute. ``bench/experiment.py`` drives it.
``profile`` names the params file the session says it started with (``ginko_lab.profiles``):
the learner's and the planner's parameters come from it, ``learner`` overrides.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Optional

__all__ = ['write_offline_run']


def write_offline_run(out: Path, *, world: str = 'default', seed: int = 0, steps: int = 2000,
                      max_hold: int = 10, sim_seed: int = 0,
                      learner: Optional[Mapping[str, Any]] = None,
                      profile: str = 'default') -> Path:
    """Wander ``steps`` steps in the pure simulator and write a run folder like a graph run's."""
    from ginko_lab.profiles import profile_file
    from ginko_learner.experience import Experience
    from ginko_learner.journal import ExperienceJournal
    from ginko_monitor.explorer import Wanderer
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world

    params_file = profile_file(profile)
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
    session = {'domain': None, 'out': str(out), 'params': str(params_file), 'profile': profile,
               'offline': True,
               'nodes': {'ginko_learner': {'parameters': dict(learner or {})},
                         'ginko_sim': {'parameters': {'world': world, 'seed': sim_seed}}}}
    (out / 'session.json').write_text(json.dumps(session, indent=2) + '\n')
    summary = {'out': str(out), 'steps': steps, 'seed': seed, 'world': world, 'offline': True,
               'tasks': []}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    return out
