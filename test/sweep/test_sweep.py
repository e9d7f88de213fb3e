"""Sweeps on Dask distributed (ginko_lab.sweep): a real scheduler and workers, a killed worker,
retries, and the same tables from a LocalCluster and a remote scheduler."""
from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ginko_lab.errors import LabError
from ginko_lab.sweep import Sweep, run_sweep
from ginko_lab.sweep_worker import die_with_parent

REPO = Path(__file__).resolve().parents[2]
GINKO = [sys.executable, str(REPO / 'scripts' / 'ginko')]
# the columns that are timings (or name the folder): all others must agree bit for bit
TIMINGS = {'learn_seconds', 'learn_seconds_sd', 'wander_seconds', 'seconds'}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _dask(*args: str, env: dict, log: Path) -> subprocess.Popen:
    """``dask ARGS`` as a user starts it, dead with this test (PR_SET_PDEATHSIG)."""
    dask = Path(sys.executable).with_name('dask')
    return subprocess.Popen([str(dask), *args], env=env, stdout=open(log, 'w'),
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            preexec_fn=die_with_parent)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def ginko():
    """``scripts/ginko ARGS`` in this environment, output captured."""
    def run(*args: str, timeout: float = 600.0) -> subprocess.CompletedProcess:
        return subprocess.run([*GINKO, *args], capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)
    return run


def _rows(path: Path) -> list[dict]:
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def _without(row: dict, keys: set) -> dict:
    return {k: v for k, v in row.items() if k not in keys}


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.2)


@pytest.mark.slow
def test_ablation_on_a_scheduler_survives_a_killed_worker_and_matches_a_local_cluster(
        ginko, tmp_path):
    args = ['ablation', '--offline', '--steps', '1000', '--seeds', '3', '--worlds', 'default',
            '--cells', 'conservative-*-active']  # 2 strategies x 3 seeds = 6 offline cells
    local = ginko(*args, '--jobs', '2', '--out', str(tmp_path / 'local'), timeout=600)
    assert local.returncode == 0, local.stdout + local.stderr
    assert 'LocalCluster of 2 worker(s)' in local.stdout

    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    scheduler = _dask('scheduler', '--host', '127.0.0.1', '--port', str(port),
                      '--no-dashboard', env=env, log=tmp_path / 'scheduler.log')
    workers = [_dask('worker', address, '--nworkers', '1', '--nthreads', '1', '--no-dashboard',
                     env={**env, 'GINKO_WORKER_RUNS': str(tmp_path / f'worker{i}')},
                     log=tmp_path / f'worker{i}.log') for i in range(2)]
    out = tmp_path / 'remote'
    try:
        _wait_for(lambda: (tmp_path / 'worker1.log').exists() and 'Starting established '
                  'connection' in (tmp_path / 'worker1.log').read_text()
                  and 'Starting established connection' in (tmp_path / 'worker0.log')
                  .read_text(), 90, 'both workers to join the scheduler')
        client = subprocess.Popen(
            [*GINKO, *args, '--scheduler', address, '--out', str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            preexec_fn=die_with_parent)
        # mid-sweep: a first cell is back and worker 0 is in the middle of another one
        running = tmp_path / 'worker0'
        _wait_for(lambda: any(out.glob('default/*/seed*/cell.json'))
                  and any(running.rglob('cell_spec.json')), 300, 'a cell back, one running')
        workers[0].send_signal(signal.SIGKILL)  # the nanny; its worker process dies with it
        workers[0].wait()
        lost = next(running.rglob('cell_spec.json')).parent  # left behind: never shipped
        stdout, _ = client.communicate(timeout=600)
    finally:
        for proc in [*workers, scheduler]:
            _stop(proc)
    assert client.returncode == 0, stdout
    assert 'the Dask scheduler at ' + address in stdout
    rows = _rows(out / 'ablation_runs.csv')
    assert len(rows) == 6 and all(r['ok'] == 'True' for r in rows), rows
    # the killed worker's cell was rescheduled on the other worker and came back
    assert (out / lost.relative_to(lost.parents[2]) / 'cell.json').is_file()
    assert str(out / lost.relative_to(lost.parents[2])) in [r['out'] for r in rows]
    # no row was made twice: a killed worker's cell is rescheduled, not retried as failed
    assert sorted((r['strategy'], r['seed']) for r in rows) == sorted(
        (r['strategy'], r['seed']) for r in _rows(tmp_path / 'local' / 'ablation_runs.csv'))
    md = (out / 'ablation.md').read_text()
    assert md.count('| 3 of 3 |') == 2, md  # every cell pooled its three runs

    # the same tables as on the LocalCluster, bit for bit but for the timings and folders
    for name, skip in (('ablation.csv', TIMINGS), ('ablation_runs.csv',
                                                    TIMINGS | {'out', 'host', 'tries'})):
        here = [_without(r, skip) for r in _rows(tmp_path / 'local' / name)]
        there = [_without(r, skip) for r in _rows(out / name)]
        assert here == there, name
    # and the same run folders: journals byte for byte, the JSON files up to their own paths
    cells = sorted(p.relative_to(out) for p in out.glob('default/*/seed*'))
    assert len(cells) == 6
    for cell in cells:
        a, b = tmp_path / 'local' / cell, out / cell
        journal = Path('memory') / 'experiences.jsonl'
        assert (a / journal).read_bytes() == (b / journal).read_bytes(), cell
        for name in ('session.json', 'summary.json'):
            assert ((a / name).read_text().replace(str(a), 'RUN')
                    == (b / name).read_text().replace(str(b), 'RUN')), (cell, name)
        ca, cb = (json.loads((d / 'cell.json').read_text()) for d in (a, b))
        assert ca.pop('spec').pop('out') == str(a) and cb.pop('spec').pop('out') == str(b)
        assert _without(ca, TIMINGS) == _without(cb, TIMINGS), cell
    assert not list((tmp_path / 'worker1').rglob('cell.json'))  # shipped back, not left


@pytest.mark.slow
def test_a_failed_run_is_retried_once_then_reported_failed_never_dropped(tmp_path):
    # targets local to the test, so that they travel by value (cloudpickle): a worker cannot
    # import this module ('test' is the standard library's package there)
    def flaky(spec: dict, folder: Path) -> dict:
        """Fails on its first try (a marker in its folder), then succeeds."""
        marker = folder / 'tried'
        if not marker.exists():
            marker.write_text('1')
            return {'spec': spec, 'ok': False, 'error': 'first try fails'}
        return {'spec': spec, 'ok': True, 'value': spec['seed'] * 10}

    def broken(spec: dict, folder: Path) -> dict:
        if spec['seed'] == 1:
            raise RuntimeError(f'seed {spec["seed"]} is broken')
        return {'spec': spec, 'ok': True, 'value': spec['seed']}

    specs = [{'out': str(tmp_path / f'seed{k}'), 'seed': k} for k in range(3)]
    seen = []
    results = run_sweep(flaky, specs, Sweep(jobs=1), root=tmp_path, progress=seen.append)
    assert [(r['ok'], r['tries'], r.get('value')) for r in results] == [
        (True, 2, 0), (True, 2, 10), (True, 2, 20)]
    assert [s.done for s in seen if s.result is not None] == [1, 2, 3]
    assert [s.retried for s in seen if s.result is not None][-1] == 3

    results = run_sweep(broken, specs, Sweep(jobs=2), root=tmp_path)
    assert [r['spec']['seed'] for r in results] == [0, 1, 2]  # in order, none dropped
    assert [(r['ok'], r['tries']) for r in results] == [(True, 1), (False, 2), (True, 1)]
    assert results[1]['error'] == 'RuntimeError: seed 1 is broken'


def test_sweep_options_are_checked_with_one_line_errors():
    with pytest.raises(LabError, match='--jobs must be >= 1'):
        Sweep(jobs=0)
    with pytest.raises(LabError, match='--scheduler needs tcp://HOST:PORT'):
        Sweep(scheduler='127.0.0.1:8786')
    with pytest.raises(LabError, match='--keep-on-workers needs --scheduler'):
        Sweep(keep_on_workers=True)


def test_cli_refuses_bad_sweep_options_with_exit_2(ginko, tmp_path):
    result = ginko('ablation', '--offline', '--keep-on-workers', '--out', str(tmp_path / 'a'))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        'ginko ablation: --keep-on-workers needs --scheduler: LocalCluster runs are written '
        'in place']
    result = ginko('run', '--seeds', '2', '--jobs', '2', '--domain', '120', '--out',
                   str(tmp_path / 'r'))
    assert result.returncode == 2
    assert 'every graph needs its own domain' in result.stderr
    assert not (tmp_path / 'r').exists()
