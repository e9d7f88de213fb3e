"""Where the session runs its processes: the lock-step pair on one core, the rest elsewhere."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ginko_commander.session import (AUTO_MOST_CPUS, LOCKSTEP_NODES, GinkoSession, SessionError,
                                     lockstep_cpus)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@given(st.frozensets(st.integers(0, 63), max_size=12),
       st.sampled_from(['off', 'lockstep', 'auto']))
def test_the_pair_gets_the_lowest_allowed_core_and_the_rest_the_others(allowed, mode):
    placed = lockstep_cpus(mode, allowed)
    if mode == 'off' or len(allowed) < 2 or (mode == 'auto' and len(allowed) > AUTO_MOST_CPUS):
        assert placed is None
    else:
        pair, rest = placed
        assert pair == {min(allowed)} and rest == allowed - pair


def test_an_unknown_placement_is_a_clear_error(tmp_path):
    with pytest.raises(SessionError, match='cpu_affinity must be one of off, lockstep, auto'):
        lockstep_cpus('fastest', {0, 1})
    with pytest.raises(SessionError, match='cpu_affinity'):
        GinkoSession(out=tmp_path / 'run', cpu_affinity='fastest')


def test_cli_refuses_an_unknown_placement_with_its_choices():
    out = subprocess.run([os.path.join(REPO, 'scripts', 'ginko'), 'up', '--cpu-affinity', 'x'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "invalid choice: 'x'" in out.stderr and 'lockstep' in out.stderr


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason='needs two allowed cores')
def test_a_process_started_beside_a_placed_session_runs_on_its_cores(tmp_path):
    session = GinkoSession(out=tmp_path / 'run', cpu_affinity='lockstep')
    pair, rest = session.cpus
    assert session.cpus_for('ginko_sim') == session.cpus_for('ginko_explorer') == pair
    assert session.cpus_for('ginko_learner') == session.cpus_for('ginko_recorder') == rest
    assert session.cpus_for('ginko_planner') is None  # it answers bursts: every core
    assert LOCKSTEP_NODES == {'ginko_sim', 'ginko_explorer', 'ginko_adapter'}  # a robot's
    assert 'the simulator and the explorer on' in session.cpus_line()
    show = [sys.executable, '-c', 'import os; print(sorted(os.sched_getaffinity(0)))']
    for name, cores in (('ginko_explorer', pair), ('ginko_monitor', rest)):
        out = subprocess.run(show, capture_output=True, text=True, timeout=60,
                             preexec_fn=session.preexec_fn(name))
        assert out.stdout.strip() == str(sorted(cores)), name
    unplaced = GinkoSession(out=tmp_path / 'other')  # the default: the OS decides
    assert unplaced.cpus is None and unplaced.cpus_line() is None
    out = subprocess.run(show, capture_output=True, text=True, timeout=60,
                         preexec_fn=unplaced.preexec_fn('ginko_explorer'))
    assert out.stdout.strip() == str(sorted(os.sched_getaffinity(0)))
