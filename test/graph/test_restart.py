"""SIGKILL the learner during a run: `scripts/ginko up` restarts it and it loses nothing it had
acknowledged."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from ginko_commander import GinkoCommander
from ginko_learner.journal import read_journal

pytestmark = [pytest.mark.ros, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    value = None
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f'timed out waiting for {what} (last: {value!r})')


def _caught_up(c: GinkoCommander) -> bool:
    """Whether the learner learned the simulator's newest step."""
    c.spin(0.1)
    status, world = c.learner_status(), c.get_world().configuration
    return status is not None and (status.last_episode, status.last_step) == (
        world.episode, world.step)


def _until_learning(c: GinkoCommander, timeout: float = 60.0) -> None:
    """Probe steps until the learner learns them: a restarted node's readers take a moment to
    match the simulator's writers, and steps taken before are not the learner's to see."""
    deadline = time.monotonic() + timeout
    while True:
        assert c.execute('move_up', 1).success
        try:
            return _wait(lambda: _caught_up(c), 2, 'a probe step to be learned')
        except AssertionError:
            assert time.monotonic() < deadline, 'the learner stopped learning'


def test_killed_learner_is_restarted_and_restores_every_acknowledged_experience(ginko_up):
    up = ginko_up('--no-record')
    with GinkoCommander(domain_id=up.domain, timeout=30.0) as c:
        for action, n in (('move_right', 40), ('move_up', 45), ('move_right', 30),
                          ('move_down', 30), ('move_left', 20)):
            assert c.execute(action, n).success
        steps = 165

        def acknowledged():
            c.spin(0.1)
            status = c.learner_status()
            return status if status is not None and status.experiences >= steps else None

        before = _wait(acknowledged, 30, 'the learner to acknowledge every step')
        assert before.experiences == steps  # the graph is idle: only these steps were taken
        model_before = c.get_model().model
        pid = up.session()['nodes']['ginko_learner']['pid']
        os.kill(pid, signal.SIGKILL)
        restarted = _wait(lambda: up.session()['nodes']['ginko_learner']['restarts'] == 1
                          and up.session()['nodes']['ginko_learner']['pid'] != pid, 30,
                          'the learner to be restarted')
        assert restarted
        model_after = _wait(lambda: (lambda r: r.model if r.success else None)(
            c.get_model()), 60, 'the restarted learner to answer')
        assert model_after.experiences == before.experiences
        assert len(model_after.regions) == len(model_before.regions)
        assert [(r.action, list(r.behaviour), r.data_count) for r in model_after.regions] == \
            [(r.action, list(r.behaviour), r.data_count) for r in model_before.regions]
        # The run goes on: the restarted learner learns new steps.
        _until_learning(c)
        learned = c.learner_status().experiences
        assert c.execute('move_up', 10).success
        _wait(lambda: _caught_up(c), 30, 'the restarted learner to learn on')
        final = c.learner_status().experiences
        assert final == learned + 10
    journal = list(read_journal(up.out / 'memory' / 'experiences.jsonl'))
    # every acknowledged step journaled once: the 165, the probe learned, the 10 after it
    assert len(journal) == final > steps + 10
    assert [e.step for e in journal] == sorted(e.step for e in journal)
    assert up.stop() == 0


NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor', 'ginko_recorder')


def _recorder_follows_again(log: Path) -> bool:
    """The restarted recorder (the log's last start) subscribed to both streams."""
    text = log.read_text()
    last = text[text.rindex('--- '):]
    return all(f'recording {t} ' in last for t in ('/ginko/configuration',
                                                   '/ginko/executed_action'))


def test_each_node_killed_in_turn_is_restarted_and_no_acknowledged_experience_is_lost(
        ginko_up):
    """SIGKILL every node once during a run: each is restarted, the run goes on, and the
    learner's memory, its journal and the bag (relearned offline) agree: every acknowledged
    experience is in all three. (Steps taken while the learner is down, or before a restarted
    node's readers matched the simulator's writers, cannot be acknowledged: the test, like the
    explorer's flow control, waits until the learner keeps up again.)"""
    up = ginko_up()
    moves = (('move_right', 12), ('move_up', 12), ('move_left', 6), ('move_down', 6))
    with GinkoCommander(domain_id=up.domain, timeout=30.0) as c:

        def run_some() -> None:
            for action, n in moves:
                assert c.execute(action, n).success
            _wait(lambda: _caught_up(c), 60, 'the learner to learn every step')

        run_some()
        for name in NODES:
            if name == 'ginko_recorder':
                # A SIGKILL loses the chunk being filled; chunks older than max_chunk_age
                # (2 s) are on disk, so quiet steps are safe.
                time.sleep(3.0)
            pid = up.session()['nodes'][name]['pid']
            os.kill(pid, signal.SIGKILL)
            _wait(lambda: up.session()['nodes'][name]['restarts'] == 1
                  and up.session()['nodes'][name]['pid'] != pid, 30, f'{name} to restart')
            if name == 'ginko_recorder':
                _wait(lambda: _recorder_follows_again(up.out / 'logs' / 'ginko_recorder.log'),
                      30, 'the restarted recorder to follow the streams')
                time.sleep(2.0)  # its readers match the simulator's writers
            elif name == 'ginko_sim':
                _wait(lambda: c.get_world().success, 30, 'the restarted simulator')
                time.sleep(2.0)  # every service of it matched (execute is not idempotent)
                # The session reset the new simulator as soon as it answered, maybe before the
                # recorder's reader matched its new writer: that configuration, the first
                # 'before' of the new episode, can then be in the learner's journal and not in
                # the bag (a clean-clone run: 506 of 507). Start the steps from a reset made
                # now that every reader has matched.
                assert c.reset().success
            elif name == 'ginko_learner':
                _wait(lambda: c.get_model().success, 60, 'the restarted learner')
            elif name == 'ginko_planner':
                # It answers on the learner's latched model (a plan or why there is none).
                _wait(lambda: 'no model' not in c.plan([8.0, 8.0], [9.5, 9.5],
                                                       [1.0, 1.0]).message, 60,
                      'the restarted planner to plan on the learner\'s model')
            _until_learning(c)
            run_some()
        c.reset()
        _until_learning(c)
        result = c.navigate([8.0, 8.0], [9.5, 9.5]) and c.wait_for_task(300)
        assert result and result.success, result
        _wait(lambda: _caught_up(c), 60, 'the learner to learn the task\'s steps')
        final = c.learner_status()
        served = c.get_model().model
    assert up.stop() == 0
    lines = '\n'.join(up.lines)
    for name in NODES:
        assert f'{name} exited with code -9; restarted' in lines, lines
    journal = list(read_journal(up.out / 'memory' / 'experiences.jsonl'))
    assert len(journal) == served.experiences == final.experiences > 5 * 36 + result.steps_taken
    # (episode, step) stays unique: the restarted simulator began a fresh episode.
    assert len({(e.episode, e.step) for e in journal}) == len(journal)
    out = subprocess.run([str(REPO / 'scripts' / 'ginko'), 'relearn', str(up.out)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    summary = json.loads((up.out / 'relearn-incremental-active-conservative' /
                          'summary.json').read_text())
    assert summary['experiences'] >= len(journal), summary  # the bag lost none of them
    assert summary['rejected'] == 0, summary
