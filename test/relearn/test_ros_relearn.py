"""A run recorded by `scripts/ginko up` relearns offline, and replays online, exactly.

The run: `scripts/ginko up` on the test's private domain, a reset once the recorder has
subscribed, then 1,500 steps through /ginko/sim/execute with actions held long enough to hit
both obstacles and the walls, and one /ginko/relearn request on the way; SIGTERM closes the
bag. Then `scripts/ginko relearn RUN` must give the learner's own memory, and
`scripts/ginko replay` onto a fresh graph must make its learner learn the same experiences.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from ginko_learner.experience import Experience
from ginko_learner.journal import read_journal
from ginko_learner.memory import RegionMemory
from ginko_learner.replay import memory_from_parameters, replay_journal
from helpers.cli import ginko

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STEPS = 1500
RELEARN_AT = 700
ACTIONS = ('move_right', 'move_left', 'move_up', 'move_down')
RECORDED = ('/ginko/configuration', '/ginko/executed_action', '/ginko/learner/parameters',
            '/ginko/learner/relearns')


def _wait(commander: Any, condition: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout} s waiting for {what}')
        commander.spin(0.05)


def _recorder_subscribed(commander: Any) -> bool:
    return all('ginko_recorder' in {i.node_name for i in
                                    commander.node.get_subscriptions_info_by_topic(topic)}
               for topic in RECORDED)


def _acknowledged(commander: Any) -> int:
    commander.spin(0.1)
    status = commander.learner_status(1.0)
    return -1 if status is None else int(status.experiences)


def _rows(regions) -> list[tuple]:
    """What a model says about each region: action, id, box, behaviour, data, mark."""
    return [(r.action, int(r.id), tuple(r.box.lower), tuple(r.box.upper),
             tuple(int(b) for b in r.behaviour), int(r.data_count), int(r.support),
             bool(r.marked_incorrect)) for r in regions]


def _record_run(commander: Any) -> None:
    """Reset, then wander 1,500 steps (bumping into everything) with one relearn request."""
    _wait(commander, lambda: _recorder_subscribed(commander), 60, 'the recorder to subscribe')
    assert commander.reset().success
    rng = np.random.default_rng(2024)
    steps = 0
    while steps < STEPS:
        repeat = min(int(rng.integers(1, 30)), STEPS - steps)
        response = commander.execute(ACTIONS[int(rng.integers(len(ACTIONS)))], repeat)
        assert response.success, response.message
        before, steps = steps, steps + repeat
        if before < RELEARN_AT <= steps:
            assert commander.relearn(repartitioning='complete', boundary='liberal').success
    _wait(commander, lambda: _acknowledged(commander) >= STEPS, 60,
          f'the learner to acknowledge {STEPS} experiences')


def _journal_experiences(run: Path) -> list[Experience]:
    return [e for e in read_journal(run / 'memory' / 'experiences.jsonl')
            if isinstance(e, Experience)]


def _recorded_parameters(bag: Path) -> dict:
    from ginko_bag.reader import BagReader

    reader = BagReader(bag)
    first = next(iter(reader.messages(topics=['/ginko/learner/parameters'])))
    return json.loads(reader.deserialize(first).data)


def test_a_recorded_run_relearns_offline_exactly_and_replays_onto_a_fresh_learner(
        ginko_up, ros_domain, ros_env):
    from ginko_commander import GinkoCommander

    up = ginko_up(name='run')
    with GinkoCommander(domain_id=ros_domain) as commander:
        _record_run(commander)
        served = commander.get_model()
    assert served.success and served.model.experiences == STEPS
    assert up.stop() == 0
    run = up.out
    assert (run / 'bag' / 'metadata.yaml').is_file()

    # Offline: the learner's own memory, from the bag alone.
    out = ginko('relearn', str(run))
    assert out.returncode == 0, out.stderr
    folder = run / 'relearn-incremental-active-conservative'
    relearned = RegionMemory.load(folder / 'memory.json')
    summary = json.loads((folder / 'summary.json').read_text())
    assert summary['experiences'] == STEPS and summary['relearns_applied'] == 1
    assert (summary['dropped'], summary['rejected']) == (0, 0)
    assert summary['online_status']['experiences'] == STEPS
    assert summary['obstacles'] == 2 and len(summary['pictures']) == 4
    # ... equals the learner's journal learned again, bit for bit,
    journal = memory_from_parameters(_recorded_parameters(run / 'bag'))
    assert replay_journal(journal, run / 'memory' / 'experiences.jsonl')[0] == STEPS
    assert relearned.to_dict() == journal.to_dict()
    # ... and the model the learner served before it stopped.
    model = served.model
    assert _rows(relearned.regions()) == _rows(model.regions)
    assert (relearned.experiences, relearned.misclassifications, relearned.repartitions) == (
        model.experiences, model.misclassifications, model.repartitions)
    assert (relearned.repartitioning, relearned.boundary) == (model.repartitioning,
                                                              model.boundary)
    assert relearned.n_regions() > 4 and relearned.misclassifications > 10  # obstacles hit

    # Online: the bag replayed onto fresh graphs, as fast as acknowledged and at recorded pace.
    recorded = _journal_experiences(run)
    for name, pace in (('fast', ['--fast']), ('paced', ['--rate', '3'])):
        fresh = ginko_up(name=f'replay-{name}')
        done = ginko('replay', str(run), '--domain', str(ros_domain), *pace, env=ros_env)
        assert done.returncode == 0, done.stdout + done.stderr
        assert f'acknowledged {STEPS} of the {STEPS} experiences' in done.stdout, done.stdout
        with GinkoCommander(domain_id=ros_domain) as commander:
            _wait(commander, lambda: _acknowledged(commander) == STEPS, 30,
                  f'the replayed learner to report {STEPS} experiences')
        assert fresh.stop() == 0
        assert _journal_experiences(fresh.out) == recorded, name
