"""SIGKILL the learner during a run: `scripts/ginko up` restarts it and it loses nothing it had
acknowledged."""
from __future__ import annotations

import os
import signal
import time

import pytest

from ginko_commander import GinkoCommander
from ginko_learner.journal import read_journal

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f'timed out waiting for {what}')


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
        model_before = c.get_model().model
        pid = up.session()['nodes']['ginko_learner']['pid']
        os.kill(pid, signal.SIGKILL)
        restarted = _wait(lambda: up.session()['nodes']['ginko_learner']['restarts'] == 1
                          and up.session()['nodes']['ginko_learner']['pid'] != pid, 30,
                          'the learner to be restarted')
        assert restarted
        model_after = _wait(lambda: (lambda r: r.model if r.success else None)(
            c.get_model()), 60, 'the restarted learner to answer')
        assert model_after.experiences >= before.experiences
        assert len(model_after.regions) == len(model_before.regions)
        assert [(r.action, list(r.behaviour), r.data_count) for r in model_after.regions] == \
            [(r.action, list(r.behaviour), r.data_count) for r in model_before.regions]
        # The run goes on: the restarted learner learns new steps.
        assert c.execute('move_up', 10).success
        _wait(lambda: (c.spin(0.1), c.learner_status())[1].experiences >= steps + 10, 30,
              'the restarted learner to learn on')
    journal = list(read_journal(up.out / 'memory' / 'experiences.jsonl'))
    assert len(journal) >= steps + 10
    assert [e.step for e in journal] == sorted(e.step for e in journal)
    assert up.stop() == 0
