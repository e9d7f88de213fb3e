#!/usr/bin/env python3
"""The chaos run: a wander during which a random node is SIGKILLed at random moments.

A ``GinkoSession`` (as ``scripts/ginko run`` starts it, recorder on) wanders with
``ginko_commander.experiment.wander`` (the paper's random wander through ``explorer_node``,
ours: the lock-step driver and the flow control) while a thread SIGKILLs one of the graph's
five nodes, chosen at random among those alive, every ``--min-gap`` to ``--max-gap`` s
(uniform, seeded), until ``--kills`` kills. The session restarts each one (a rate budget:
``--max-restarts`` per node per minute); wanders of ``--steps`` follow one another until the
kills are done, then one more wander without kills shows the graph goes on. Then:

- every experience the learner acknowledged (``/ginko/learner/status``: the count and the
  (episode, step) it had learned, seen by the bench as they came) must be in its memory
  (``/ginko/get_model``) and its journal (``memory/experiences.jsonl``), and the memory must
  hold what the journal holds: ``chaos_experiences_lost`` counts those missing (target 0);
- the bag, repaired (``ginko_bag.repair``) and read as the lab reads it, holds every
  journalled (episode, step) except those inside the chunks a killed recorder had not
  finished: ``chaos_bag_steps_lost`` counts them (reported; 0 when no recorder was killed).

The last line is one JSON object: ``chaos_kills``, ``chaos_experiences_lost``,
``chaos_bag_steps_lost`` and the details. Exit 1 when the run failed (fewer kills than asked,
a wander that stopped, an experience lost, a bag step lost with no recorder killed).

Usage: ``python bench/chaos.py [--kills 20] [--steps 3000] [--domain 207] [--out DIR]`` in the
project's environment (``eval "$(scripts/ginko env)"``).
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor', 'ginko_recorder')


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--kills', type=int, default=20, help='SIGKILLs (default 20)')
    parser.add_argument('--steps', type=int, default=3000,
                        help='steps of each wander; wanders follow until the kills are done')
    parser.add_argument('--min-gap', type=float, default=0.5, help='s between kills, least')
    parser.add_argument('--max-gap', type=float, default=2.5, help='s between kills, most')
    parser.add_argument('--max-restarts', type=int, default=60,
                        help='restarts of one node allowed per minute (the session\'s budget; '
                             'default 60: above this run\'s kill rate)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the kills and wanders')
    parser.add_argument('--domain', type=int, default=207, help='ROS_DOMAIN_ID of the graph')
    parser.add_argument('--out', type=Path, help='keep the run folder here (default: a '
                                                 'temporary one, removed)')
    args = parser.parse_args(argv)
    if args.kills < 1 or args.steps < 1 or not 0 < args.min_gap <= args.max_gap \
            or args.max_restarts < 1:
        parser.error('--kills, --steps and --max-restarts must be >= 1 and '
                     '0 < --min-gap <= --max-gap')
    if not 0 <= args.domain <= 232:
        parser.error(f'--domain must be 0..232, got {args.domain}')
    return args


class Killer(threading.Thread):
    """SIGKILLs a random live node of ``session`` every ``gap`` s until ``target`` kills."""

    def __init__(self, session, target: int, gap: tuple[float, float], seed: int) -> None:
        super().__init__(daemon=True)
        self.session, self.target, self.gap = session, target, gap
        self.rng = random.Random(seed)
        self.kills: list[tuple[float, str, int]] = []  # (seconds since start, node, pid)
        self.halt = threading.Event()
        self.start_time = time.monotonic()

    def run(self) -> None:
        while len(self.kills) < self.target and not self.halt.wait(self.rng.uniform(*self.gap)):
            alive = [n for n in self.session.nodes if n.name in NODES and n.alive()]
            if not alive:
                continue
            node = self.rng.choice(alive)
            pid = node.process.pid
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                continue
            self.kills.append((round(time.monotonic() - self.start_time, 2), node.name, pid))

    @property
    def done(self) -> bool:
        return len(self.kills) >= self.target


def _settled_model(commander, session, timeout: float = 180.0):
    """The learner's model once every node runs and its status stopped moving for 3 s."""
    from ginko_commander.errors import CommanderError
    deadline = time.monotonic() + timeout
    last, since = None, time.monotonic()
    while time.monotonic() < deadline:
        session.supervise()
        commander.spin(0.2)
        status = commander.learner_status()
        now = (status.experiences, status.last_episode, status.last_step) if status else None
        if now != last:
            last, since = now, time.monotonic()
        if (all(n.alive() for n in session.nodes) and session._sim_reset is None
                and time.monotonic() - since > 3.0):
            try:
                answer = commander.get_model()
            except CommanderError:
                continue
            if answer.success:
                return answer.model, status
    raise SystemExit('chaos: the graph did not settle after the kills')


def _bag_steps(bag_folder: Path) -> tuple[set, dict]:
    """(episode, step) of every experience in the repaired bag, and the repair's report."""
    from ginko_bag.repair import repair_bag
    from ginko_lab.bag_columns import open_bag
    from ginko_lab.runs import bag_entries
    report = repair_bag(bag_folder)
    entries = bag_entries(open_bag(bag_folder))
    steps = {(e.episode, e.step) for e in entries if not isinstance(e, dict)}
    return steps, {'files_repaired': report.files_repaired,
                   'messages_saved': report.messages_saved}


def chaos(out: Path, args: argparse.Namespace, say=print) -> dict:
    """One chaos run in the run folder ``out``; the figures."""
    from ginko_commander import GinkoCommander
    from ginko_commander.errors import CommanderError
    from ginko_commander.experiment import wander
    from ginko_commander.session import GinkoSession
    from ginko_learner.journal import read_journal

    session = GinkoSession(out=out, domain=args.domain, max_restarts=args.max_restarts)
    session.start()
    acknowledged: dict[tuple[int, int], int] = {}  # (episode, step) -> experiences then
    wanders, error = [], None
    killer = Killer(session, args.kills, (args.min_gap, args.max_gap), args.seed)
    started = time.monotonic()
    try:
        with GinkoCommander(domain_id=session.domain, timeout=30.0) as commander:

            def seen(learned: int, steps: int) -> None:
                status = commander.learner_status()
                if status is not None and status.experiences > 0:  # 0: nothing acknowledged
                    key = (status.last_episode, status.last_step)
                    acknowledged[key] = max(acknowledged.get(key, 0), status.experiences)

            killer.start()
            i = 0
            try:
                while True:
                    calm = killer.done  # the last wander: no kills during it
                    run = wander(session, commander, args.steps, args.seed + i, grace=5.0,
                                 progress=seen, say=lambda line: say(f'  {line}'))
                    wanders.append({'steps': run.steps, 'learned': run.learned,
                                    'seconds': round(run.seconds, 1), 'calm': calm})
                    say(f'wander {i}: {run.learned} of {run.steps} steps learned in '
                        f'{run.seconds:.1f} s, {len(killer.kills)} kills so far')
                    i += 1
                    if calm:
                        break
            except CommanderError as err:
                error = str(err)
            finally:
                killer.halt.set()
                killer.join()
            model, status = _settled_model(commander, session)
            seen(0, 0)
    finally:
        session.stop()
    seconds = time.monotonic() - started
    journal = [e for e in read_journal(out / 'memory' / 'experiences.jsonl')
               if not isinstance(e, dict)]
    journal_steps = {(e.episode, e.step) for e in journal}
    most = max(acknowledged.values(), default=0)
    missing = sorted(key for key in acknowledged if key not in journal_steps)
    missing_in_journal = len(missing)
    lost = (max(0, most - model.experiences) + max(0, most - len(journal))
            + missing_in_journal + abs(model.experiences - len(journal)))
    bag_steps, repair = _bag_steps(out / 'bag')
    by_node = Counter(name for _, name, _ in killer.kills)
    restarts = {n.name: n.restarts for n in session.nodes}
    return {
        'chaos_kills': len(killer.kills), 'chaos_experiences_lost': lost,
        'chaos_bag_steps_lost': len(journal_steps - bag_steps),
        'chaos_kills_by_node': dict(sorted(by_node.items())),
        'chaos_restarts': restarts,
        'chaos_experiences_acknowledged': most,
        'chaos_memory_experiences': model.experiences,
        'chaos_journal_experiences': len(journal),
        'chaos_bag_experiences': len(bag_steps),
        'chaos_bag_only_steps': len(bag_steps - journal_steps),
        'chaos_acknowledgements_checked': len(acknowledged),
        'chaos_acknowledged_not_journalled': missing[:10],
        'chaos_wanders': wanders,
        'chaos_steps_asked': sum(w['steps'] for w in wanders),
        'chaos_seconds': round(seconds, 1),
        'chaos_error': error, 'chaos_bag_repair': repair,
        'chaos_kill_times': [t for t, _, _ in killer.kills],
        'load_average': [round(x, 2) for x in os.getloadavg()],
    }


def verdict(figures: dict, target: int) -> list[str]:
    """What failed (empty: the run rode the kills out)."""
    wrong = []
    if figures['chaos_kills'] < target:
        wrong.append(f'{figures["chaos_kills"]} kills of {target}')
    if figures['chaos_error']:
        wrong.append(f'the wander stopped: {figures["chaos_error"]}')
    if figures['chaos_experiences_lost']:
        wrong.append(f'{figures["chaos_experiences_lost"]} acknowledged experiences lost')
    if figures['chaos_bag_steps_lost'] and not figures['chaos_kills_by_node'].get(
            'ginko_recorder'):
        wrong.append(f'{figures["chaos_bag_steps_lost"]} bag steps lost with no recorder '
                     f'killed')
    if not figures['chaos_wanders'] or not figures['chaos_wanders'][-1]['calm'] or \
            figures['chaos_wanders'][-1]['learned'] == 0:
        wrong.append('no wander learned after the kills')
    return wrong


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='ginko-chaos-') as tmp:
        out = (args.out or Path(tmp) / 'run').resolve()
        figures = chaos(out, args)
    for what in ('chaos_kills', 'chaos_kills_by_node', 'chaos_restarts',
                 'chaos_experiences_acknowledged', 'chaos_memory_experiences',
                 'chaos_journal_experiences', 'chaos_bag_experiences', 'chaos_experiences_lost',
                 'chaos_bag_steps_lost', 'chaos_steps_asked', 'chaos_seconds', 'load_average'):
        print(f'{what:34} {figures[what]}')
    wrong = verdict(figures, args.kills)
    for line in wrong:
        print(f'FAILED: {line}')
    print(json.dumps(figures))
    return 1 if wrong else 0


if __name__ == '__main__':
    sys.exit(main())
