"""bench/chaos.py at a small size: 8 SIGKILLs of random nodes 0.5-2.5 s apart during a wander;
the run rides them out and no acknowledged experience is missing from the memory or the
journal (the full size, 20+ kills: docs/reliability.md, "Chaos")."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]
KILLS = 8


def test_random_sigkills_during_a_wander_lose_no_acknowledged_experience(ros_env, ros_domain,
                                                                         tmp_path):
    out = subprocess.run(
        [sys.executable, str(REPO / 'bench' / 'chaos.py'), '--kills', str(KILLS),
         '--steps', '1500', '--seed', '3', '--domain', str(ros_domain),
         '--out', str(tmp_path / 'run')],
        capture_output=True, text=True, env=ros_env, timeout=900)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-4000:]
    figures = json.loads(out.stdout.strip().splitlines()[-1])
    assert figures['chaos_kills'] == KILLS, figures
    assert sum(figures['chaos_kills_by_node'].values()) == KILLS, figures
    restarts = figures['chaos_restarts']
    for name, kills in figures['chaos_kills_by_node'].items():
        assert restarts[name] == kills, (name, figures)  # each kill restarted, nothing else
    assert figures['chaos_error'] is None, figures
    assert figures['chaos_experiences_lost'] == 0, figures
    assert figures['chaos_memory_experiences'] == figures['chaos_journal_experiences'] \
        >= figures['chaos_experiences_acknowledged'] > 0, figures
    last = figures['chaos_wanders'][-1]
    assert last['calm'] and last['learned'] == last['steps'], figures  # learning goes on
    if not figures['chaos_kills_by_node'].get('ginko_recorder'):
        assert figures['chaos_bag_steps_lost'] == 0, figures
