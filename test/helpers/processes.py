"""What the reliability tests read about the node processes of a run: PIDs, memory, environment,
whether the planner survived a load."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any


def node_pid(up: Any, name: str) -> int:
    """A node's PID from the run folder's session.json."""
    return int(up.session()['nodes'][name]['pid'])


def rss_kib(pid: int) -> int:
    """Resident set size of a process (VmRSS in /proc/PID/status), in KiB."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise AssertionError(f'no VmRSS for process {pid}')


def environ_of(pid: int) -> dict[str, str]:
    """The environment a process was started with (/proc/PID/environ)."""
    raw = Path(f'/proc/{pid}/environ').read_bytes()
    return dict(item.split('=', 1) for item in raw.decode(errors='replace').split('\0')
                if '=' in item)


def alive(pid: int) -> bool:
    """Whether a process with this PID exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def planner_survived(up: Any, pid: int) -> None:
    """After a load on /ginko/plan: the planner is the process it was (``pid``, alive), no node
    was restarted, the planner logged no traceback and no lost response, and `up` stops with
    exit code 0."""
    session = up.session()
    planner = session['nodes']['ginko_planner']
    assert planner['pid'] == pid and planner['restarts'] == 0, session['events']
    assert alive(pid)
    for name, node in session['nodes'].items():
        assert node['restarts'] == 0, (name, session['events'])
    log = (up.out / 'logs' / 'ginko_planner.log').read_text(errors='replace')
    assert 'Traceback' not in log and 'failed to send response' not in log, log[-3000:]
    assert up.stop() == 0


def start_learner(ros_env: dict[str, str], python: str, log: Path) -> subprocess.Popen[bytes]:
    """A learner node whose streams the test publishes itself (as node ``ginko_test_graph``)."""
    with log.open('w') as out:
        return subprocess.Popen([python, '-m', 'ginko_learner.learner_node', '--ros-args',
                                 '-p', 'publish_period:=0.05',
                                 '-p', 'executors:=[ginko_test_graph]'],  # the test's node
                                env=ros_env, stdout=out, stderr=subprocess.STDOUT)
