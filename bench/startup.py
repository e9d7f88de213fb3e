#!/usr/bin/env python3
"""Start-up time of `scripts/ginko up`: from process start to its 'GINKO is up' line and to its
services answering this process, beside one bare rclpy node process to its first answer.

Each repetition starts ``scripts/ginko up --domain D --out TMPDIR`` twice, alternating: with
``--no-record`` (the figure of earlier runs) and with the recorder on, as users run it (this
Python, so in the project environment no set-up check runs), and times, from just before the
process is started: its first output line, the 'GINKO is up' line, and the first answer this
process gets from every service of the graph (asked as soon as each is discovered, again when
an answer is lost; requests that change nothing: a plan, a classification, the model, the world,
a reset to the start before anything moved, and an execute, a relearn and an assist that are
refused, since a refusal is an answer too). ``services_ready_s`` keeps its meaning (the three
services /ginko/plan, /ginko/get_model and /ginko/sim/get_world, recorder off);
``every_service_ready_s`` and ``every_service_ready_recording_s`` are every service, recorder
off and on. Then ``up`` is stopped with SIGTERM by PID and
waited for; the node PIDs of its session.json are checked to be gone. The peer, in the same
run and alternating with ``up``: one bare rclpy process (``std_srvs/Trigger`` server, a
single-threaded ``spin_once`` loop) timed the same way to its first answer, and four such
processes started at once (as ``up`` starts its four nodes) to the last first answer: on this
machine Fast DDS with localhost-only discovery sometimes sees a participant of such a group only
at its first periodic announcement, about 3 s late, which shows there as it does in ``up``.
Every probe uses a fresh rclpy context made before the clock starts. Target (issue 9): under
5 s.

Usage (in the project environment, e.g. after ``eval "$(scripts/ginko env)"``):
    bench/startup.py [--repeats 3] [--domain 122]
The last line is one JSON object: up_ready_s (median to 'GINKO is up', recorder off),
up_ready_max_s, bare_node_ready_s (median), services_ready_s (median to the three answering,
recorder off), every_service_ready_s (every service, recorder off), up_ready_recording_s,
every_service_ready_recording_s and its max (recorder on), bare_4_nodes_ready_s (median),
repeats. What the figures exclude: set-up (the workspace is built), and the first rclpy import
of this process (the probe's context is made before the clock starts).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from benchkit import (BARE_SERVER, BenchError, BenchNode, acquire_domain, check_domain,
                      check_modules, die_with_parent, stop_on_signals)

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
PROG = 'startup'
ROOT = Path(__file__).resolve().parents[1]
GINKO = ROOT / 'scripts' / 'ginko'
SERVICES = ('/ginko/sim/get_world', '/ginko/get_model', '/ginko/plan')
"""The three services of the earlier figure (``services_ready_s``)."""
UP_LINE = 'GINKO is up'
TARGET_S = 5.0



STARTED: list[subprocess.Popen] = []
"""Every process this bench started and has not yet seen exit."""


def start(argv: list[str], env: dict[str, str], **kwargs) -> subprocess.Popen:
    process = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL,
                               start_new_session=True, preexec_fn=die_with_parent, **kwargs)
    STARTED.append(process)
    return process


def stop(process: subprocess.Popen, timeout: float) -> tuple[int, float, bool]:
    """SIGTERM by PID and wait: (exit code, seconds to exit, whether it had to be killed)."""
    t = time.perf_counter()
    killed = False
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        killed = True
    if process in STARTED:
        STARTED.remove(process)
    return process.returncode, time.perf_counter() - t, killed


def stop_all() -> None:
    for process in list(STARTED):
        stop(process, 30.0)


class Probe(BenchNode):
    """A fresh rclpy context and node of this process that asks services until they answer."""

    def __init__(self, domain: int, services: dict) -> None:
        super().__init__(domain, 'bench_startup_probe')
        self.clients = {name: (self.node.create_client(kind, name), request)
                        for name, (kind, request) in services.items()}
        self.answered: dict[str, float] = {}
        self.discovered: dict[str, float] = {}
        self.sends: dict[str, int] = {name: 0 for name in services}
        self.responses: dict[str, object] = {}
        self._pending: dict[str, tuple[object, float]] = {}

    def poll(self, t0: float, resend_after: float = 1.0) -> None:
        """Ask every service not answered yet that is discovered; spin once briefly."""
        now = time.perf_counter()
        for name, (client, request) in self.clients.items():
            if name in self.answered:
                continue
            pending = self._pending.get(name)
            if pending is None:
                if client.service_is_ready():
                    self.discovered.setdefault(name, now - t0)
                    self.sends[name] += 1
                    self._pending[name] = (client.call_async(request), now)
                continue
            future, sent = pending
            if future.done():
                del self._pending[name]
                if future.result() is not None:
                    self.answered[name] = now - t0
                    self.responses[name] = future.result()
            elif now - sent > resend_after:  # an answer lost right after discovery: ask again
                client.remove_pending_request(future)
                del self._pending[name]
        self.executor.spin_once(timeout_sec=0.01)



def _alive(pid: int, marker: str) -> bool:
    """Whether ``pid`` is still a running (not zombie) process whose command has ``marker``."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            if f.read().rsplit(')', 1)[1].split()[0] == 'Z':
                return False
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            return marker.encode() in f.read()
    except (OSError, IndexError):
        return False


def every_service() -> dict:
    """Every service of the graph with a request that changes nothing (or is refused)."""
    from ginko_msgs.srv import (Assist, Classify, ExecuteAction, GetModel, GetWorld, Plan,
                                Relearn, Reset)
    return {'/ginko/sim/get_world': (GetWorld, GetWorld.Request()),
            '/ginko/get_model': (GetModel, GetModel.Request()),
            '/ginko/plan': (Plan, Plan.Request(goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5],
                                               start=[1.0, 1.0])),
            '/ginko/classify': (Classify, Classify.Request(action='move_right',
                                                           configuration=[1.0, 1.0])),
            '/ginko/sim/reset': (Reset, Reset.Request()),
            '/ginko/sim/execute': (ExecuteAction, ExecuteAction.Request(action='no_such_action')),
            '/ginko/relearn': (Relearn, Relearn.Request(repartitioning='no_such_strategy')),
            '/ginko/assist': (Assist, Assist.Request(request_id=2**63))}


def up_once(domain: int, out: Path, timeout: float, env: dict[str, str],
            record: bool = False) -> dict:
    """One `scripts/ginko up`: times to its first line, each service, 'GINKO is up', stop."""
    services = every_service()
    probe = Probe(domain, services)
    lines: list[tuple[float, str]] = []
    try:
        argv = [sys.executable, str(GINKO), 'up', '--domain', str(domain), '--out', str(out)]
        if not record:
            argv.append('--no-record')
        t0 = time.perf_counter()
        process = start(argv, env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                        bufsize=1)

        def read() -> None:
            for line in process.stdout:
                lines.append((time.perf_counter() - t0, line.rstrip('\n')))

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        up_s = None
        while True:
            if up_s is None:
                up_s = next((t for t, line in list(lines) if line.startswith(UP_LINE)), None)
            if up_s is not None and len(probe.answered) == len(services):
                break
            error = next((line for _, line in list(lines) if line.startswith('error:')), None)
            if error is not None:
                raise BenchError(f'scripts/ginko up failed: {error}')
            if process.poll() is not None and up_s is None:
                last = lines[-1][1] if lines else '(no output)'
                raise BenchError(f'scripts/ginko up exited with code {process.returncode} '
                                 f'before it was up; its last line: {last}')
            if time.perf_counter() - t0 > timeout:
                missing = [s for s in services if s not in probe.answered]
                raise BenchError(f'scripts/ginko up not ready after {timeout:.0f} s '
                                 f'({"no " + repr(UP_LINE) + " line" if up_s is None else ""}'
                                 f'{"; " if up_s is None and missing else ""}'
                                 f'{"no answer from " + ", ".join(missing) if missing else ""}); '
                                 f'its output is in {out}')
            probe.poll(t0)
        code, stop_s, killed = stop(process, 30.0)
        reader.join(timeout=5.0)
    finally:
        probe.close()
    if killed:
        raise BenchError('scripts/ginko up did not exit within 30 s of SIGTERM (killed)')
    leftovers = []
    try:
        session = json.loads((out / 'session.json').read_text())
        for name, node in (session.get('nodes') or {}).items():
            pid = node.get('pid')
            if pid and _alive(int(pid), f'__node:={name}'):
                leftovers.append(f'{name} (pid {pid})')
                os.kill(int(pid), signal.SIGTERM)
    except (OSError, ValueError):
        pass
    if leftovers:
        raise BenchError(f'nodes still running after `up` exited: {", ".join(leftovers)} '
                         '(sent SIGTERM)')
    first = lines[0][0] if lines else float('nan')
    plan = probe.responses.get('/ginko/plan')
    return {'first_line_s': first, 'up_s': up_s, 'services': dict(probe.answered),
            'services_s': max(probe.answered[name] for name in SERVICES),
            'every_service_s': max(probe.answered.values()), 'record': record,
            'stop_s': stop_s, 'exit_code': code,
            'plan_success': bool(plan and plan.success),
            'plan_message': getattr(plan, 'message', ''),
            'resent': sum(probe.sends.values()) - len(services)}


def bare_once(domain: int, timeout: float, env: dict[str, str], count: int = 1) -> float:
    """Seconds from starting ``count`` bare rclpy server processes at once to the last first
    answer here."""
    from std_srvs.srv import Trigger
    names = [f'/bench/trigger_{k}' for k in range(count)]
    probe = Probe(domain, {name: (Trigger, Trigger.Request()) for name in names})
    processes = []
    try:
        t0 = time.perf_counter()
        processes = [start([sys.executable, '-c', BARE_SERVER, name], env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                     for name in names]
        while len(probe.answered) < count:
            for process in processes:
                if process.poll() is not None:
                    err = (process.stderr.read() or '').strip().splitlines()
                    raise BenchError(f'a bare rclpy server exited with code '
                                     f'{process.returncode}: {err[-1] if err else "(no output)"}')
            if time.perf_counter() - t0 > timeout:
                raise BenchError(f'the bare rclpy servers did not answer in {timeout:.0f} s')
            probe.poll(t0)
        ready = max(probe.answered.values())
    finally:
        for process in processes:
            stop(process, 10.0)
        probe.close()
    return ready


def check_setup(domain: int) -> None:
    """One clear line when the environment is missing or the domain is taken."""
    check_modules((('rclpy', 'rclpy (the ROS 2 wheels)'), ('std_srvs.srv', 'std_srvs'),
                   ('ginko_msgs.srv', 'ginko_msgs (the built workspace)'),
                   ('ginko_commander.session', 'ginko_commander')))
    if not GINKO.is_file():
        raise BenchError(f'{GINKO} is missing')
    acquire_domain(domain).close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=3, help='runs of up and of the bare node')
    parser.add_argument('--domain', type=int, default=122, help='ROS_DOMAIN_ID (0..232)')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='seconds one start may take before it counts as failed')
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error('--repeats must be >= 1')
    check_domain(parser, args.domain)
    stop_on_signals()
    env = {**os.environ, 'ROS_DOMAIN_ID': str(args.domain), 'PYTHONUNBUFFERED': '1'}
    tmp = Path(tempfile.mkdtemp(prefix='ginko-startup-'))
    ups: list[dict] = []
    recording: list[dict] = []
    bares: list[float] = []
    bares4: list[float] = []
    failure = None
    try:
        check_setup(args.domain)
        for k in range(args.repeats):
            lock = acquire_domain(args.domain)  # ours while the bare node uses the domain
            try:
                bares.append(bare_once(args.domain, args.timeout, env))
                bares4.append(bare_once(args.domain, args.timeout, env, count=4))
            finally:
                lock.close()
            for record in (k % 2 == 1, k % 2 == 0):  # which arm goes first alternates
                out = tmp / f'up-{k + 1}-{"rec" if record else "norec"}'
                (recording if record else ups).append(
                    up_once(args.domain, out, args.timeout, env, record=record))
                shutil.rmtree(out, ignore_errors=True)
    except BenchError as err:
        failure = (f'{PROG}: error: {err}', 2)
        if str(tmp) not in str(err):  # keep the logs only when the message points to them
            shutil.rmtree(tmp, ignore_errors=True)
    except KeyboardInterrupt:
        failure = (f'{PROG}: interrupted; every process it started was stopped', 130)
        shutil.rmtree(tmp, ignore_errors=True)
    except Exception as err:  # e.g. the domain taken between two runs
        failure = (f'{PROG}: error: {type(err).__name__}: {err}', 2)
    finally:
        stop_all()
    if failure is not None:
        print(failure[0], file=sys.stderr)
        return failure[1]
    shutil.rmtree(tmp, ignore_errors=True)

    def med(values):
        return statistics.median(values)

    up_ready = [u['up_s'] for u in ups]
    services_ready = [u['services_s'] for u in ups]
    every_ready = [u['every_service_s'] for u in ups]
    rec_up = [u['up_s'] for u in recording]
    rec_every = [u['every_service_s'] for u in recording]
    rows = [("first output line ('starting GINKO ...')", [u['first_line_s'] for u in ups], '')]
    rows += [(f'{name} answers this process', [u['services'][name] for u in ups], '')
             for name in SERVICES]
    rows += [('all three services answer', services_ready,
              'pass' if max(services_ready) < TARGET_S else 'FAIL'),
             (f'every service ({len(ups[0]["services"])}) answers', every_ready, ''),
             (f"'{UP_LINE}' printed", up_ready, 'pass' if max(up_ready) < TARGET_S else 'FAIL'),
             (f"recorder on: '{UP_LINE}' printed", rec_up, ''),
             ('recorder on: every service answers', rec_every,
              'pass' if max(rec_every) < TARGET_S else 'FAIL'),
             ('SIGTERM to exit (stop)', [u['stop_s'] for u in ups], ''),
             ('bare rclpy node process: first answer', bares, ''),
             ('4 bare node processes at once: all answer', bares4, '')]
    runs = ''.join(f'{"run " + str(k + 1):>8}' for k in range(args.repeats))
    print(f'scripts/ginko up (--no-record, then with the recorder on, alternating), domain '
          f'{args.domain}, {args.repeats} repeats, seconds from process start (python '
          f'{sys.executable}); bare nodes alternating')
    print(f'{"what":<44}{runs} {"median":>8} {"max":>8}  target < {TARGET_S:g} s')
    for name, values, verdict in rows:
        cells = ''.join(f'{v:>8.2f}' for v in values)
        print(f'{name:<44}{cells} {med(values):>8.2f} {max(values):>8.2f}  {verdict}')
    print(f"'{UP_LINE}' median {med(up_ready):.2f} s, max {max(up_ready):.2f} s: "
          f"{'pass' if max(up_ready) < TARGET_S else 'FAIL'} (< {TARGET_S:g} s); "
          f'{med(up_ready) / med(bares):.1f}x the bare node; exit codes on SIGTERM '
          f'{[u["exit_code"] for u in ups]}; requests asked again (answer lost): '
          f'{sum(u["resent"] for u in ups)}')
    both = ups + recording
    others = sorted({u['plan_message'].split(':')[0] for u in both if not u['plan_success']})
    print(f'first /ginko/plan answers: {sum(u["plan_success"] for u in both)} of {len(both)} '
          f'with a plan' + (f'; the others said {", ".join(repr(m) for m in others)}' if others
                            else ''))
    print(json.dumps({'up_ready_s': round(med(up_ready), 3),
                      'up_ready_max_s': round(max(up_ready), 3),
                      'bare_node_ready_s': round(med(bares), 3),
                      'services_ready_s': round(med(services_ready), 3),
                      'every_service_ready_s': round(med(every_ready), 3),
                      'up_ready_recording_s': round(med(rec_up), 3),
                      'every_service_ready_recording_s': round(med(rec_every), 3),
                      'every_service_ready_recording_max_s': round(max(rec_every), 3),
                      'bare_4_nodes_ready_s': round(med(bares4), 3),
                      'repeats': args.repeats}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
