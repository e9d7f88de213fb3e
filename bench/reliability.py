#!/usr/bin/env python3
"""GINKO's reliability in one run: bad inputs, killed nodes, a recorded stream, restored memory.

1. Bad inputs: a graph started by ``scripts/ginko up`` gets the graph tests' bad request on
   every service and the action (``test/graph/bad_client.py``), then random ``/ginko/plan``
   requests (``test/reliability/fuzz_client.py``) until ``--fuzz`` malformed ones went out, with
   the valid and the odd (legal, e.g. a start outside the room) ones the fuzzer mixes in counted
   apart. Answered = a malformed one answered ``success: false`` with a message; a valid or odd
   one answered, every plan checked against the model (an OQB chain from the start into the
   goal: ``fuzz_client.plan_problem``).
2. Faults: every node is killed with SIGKILL in turn; survived = ``up`` restarted it and its
   service answered again (the recorder: steps executed after its restart are in the bag a
   reader opens). Before the learner is killed the bench executes steps and waits for
   their acknowledgement; the restarted learner's log says how many experiences it restored.
3. Node deaths: restarts that bad inputs caused (the fault phase's own kills not counted).
4. Recording: ``bench/recorder.py``'s live stream (``--rate`` Hz for ``--seconds`` s) into a
   recorder process: published vs recorded.
5. Hostile peers (``bench/reliability_hostile.py``): fake steps beside the simulator, a command
   flood with distinct sources (node RSS, unreported gaps), flipped bits in a bag's chunks, and
   SIGSTOP of every node in turn.

Prints a table; the last line is one JSON object with ``bad_inputs_tried`` and
``bad_inputs_malformed`` (both: malformed requests only), ``bad_inputs_answered``,
``valid_requests``, ``odd_requests`` (and ``*_right``, ``plans_checked``), ``node_deaths``,
``faults_injected``, ``faults_survived``, ``experiences_acknowledged``, ``experiences_restored``
(the learner's log), ``experiences_served_after_restart`` (``/ginko/get_model``),
``experiences_journalled``, ``messages_published``, ``messages_recorded``,
``false_experiences_learned``, ``max_node_rss_mb``, ``gaps_unreported``,
``corrupt_chunks_detected`` (of ``corrupt_chunks_injected``) and ``hung_nodes_restarted`` (of
``hung_nodes_injected``).

Usage: ``python bench/reliability.py [--fuzz 10000] [--seconds 60] [--domain 206]`` in the
project's environment (``eval "$(scripts/ginko env)"``).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor', 'ginko_recorder')
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--fuzz', type=int, default=10_000, help='random /ginko/plan requests')
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='duration of the recorded 1 kHz stream (default 60)')
    parser.add_argument('--rate', type=float, default=1000.0, help='stream rate in Hz')
    parser.add_argument('--flood-seconds', type=float, default=10.0,
                        help='duration of the command flood (default 10)')
    parser.add_argument('--domain', type=int, default=206,
                        help='ROS_DOMAIN_ID of the graph; the stream uses the next one')
    args = parser.parse_args(argv)
    if args.fuzz < 0 or args.seconds <= 0 or args.rate <= 0 or not 0 <= args.domain <= 231:
        parser.error('--fuzz must be >= 0, --seconds and --rate > 0, --domain 0..231 (the '
                     'stream uses domain + 1)')
    return args


class Up:
    """``scripts/ginko up`` as a user runs it, stopped by PID."""

    def __init__(self, domain: int, out: Path) -> None:
        self.out = out
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            [str(REPO / 'scripts' / 'ginko'), 'up', '--domain', str(domain), '--out', str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, 'ROS_DOMAIN_ID': str(domain)})
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait_ready(self, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while not any(line.startswith('GINKO is up') for line in self.lines):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit('reliability: scripts/ginko up did not start:\n'
                                 + '\n'.join(self.lines[-20:]))
            time.sleep(0.1)

    def session(self) -> dict:
        return json.loads((self.out / 'session.json').read_text())

    def restarts(self) -> int:
        return sum(n['restarts'] for n in self.session()['nodes'].values())

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


def _wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if predicate():
                return True
        except Exception:  # a service not back yet
            pass
        time.sleep(0.2)
    return False


def bad_inputs(domain: int, fuzz: int) -> dict:
    """The graph tests' bad requests on every interface, then the plan fuzzer."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    out = subprocess.run([sys.executable, str(REPO / 'test' / 'graph' / 'bad_client.py'),
                          str(domain)], capture_output=True, text=True, env=env, timeout=900)
    cases = [json.loads(line) for line in out.stdout.splitlines() if line.startswith('{')]
    bad = [c for c in cases if c['case'] != 'plan/still_answers']
    interface_ok = sum(1 for c in bad if not c['success'] and c['message'])
    fuzzed = subprocess.run(  # until ``fuzz`` malformed ones went out, valid and odd between
        [sys.executable, str(REPO / 'test' / 'reliability' / 'fuzz_client.py'), str(domain),
         '--malformed', str(fuzz), '--warmup', '0'],
        capture_output=True, text=True, env=env, timeout=3600)
    done = next((json.loads(line) for line in fuzzed.stdout.splitlines()
                 if '"event": "done"' in line), None)
    if done is None:
        raise SystemExit(f'reliability: the fuzz client failed:\n{fuzzed.stdout[-2000:]}'
                         f'{fuzzed.stderr[-2000:]}')
    if out.returncode != 0:
        raise SystemExit(f'reliability: bad_client.py exited with {out.returncode}:\n'
                         f'{out.stderr[-2000:]}')
    by = done['by_expect']  # fail: malformed; ok: valid; any: legal but odd
    return {'interface_tried': len(bad), 'interface_answered': interface_ok,
            'fuzz_sent': done['sent'], 'fuzz_answered': done['answered'] - done['wrong'],
            'fuzz_lost': done['lost'], 'fuzz_wrong': done['wrong'],
            'fuzz_rate': done.get('rate'), 'plans_checked': done['plans_checked'],
            'malformed': len(bad) + by['fail']['sent'],
            'malformed_answered': interface_ok + by['fail']['answered'] - by['fail']['wrong'],
            'valid': by['ok']['sent'], 'valid_right': by['ok']['answered'] - by['ok']['wrong'],
            'odd': by['any']['sent'], 'odd_right': by['any']['answered'] - by['any']['wrong'],
            'fuzz_exit': fuzzed.returncode}


def _recorder_records(c, bag: Path) -> bool:
    """Whether the (restarted) recorder records: steps executed now are, once their chunk is
    written (max_chunk_age 2 s), in the bag as the lab reads it."""
    from ginko_lab.bag_columns import open_bag
    from ginko_lab.runs import bag_entries
    c.execute('move_up', 5)
    world = c.get_world().configuration
    time.sleep(3.0)
    steps = {(e.episode, e.step) for e in bag_entries(open_bag(bag, salvage=True))
             if not isinstance(e, dict)}
    return (world.episode, world.step) in steps


def faults(up: Up, domain: int) -> dict:
    """SIGKILL each node in turn; acknowledged vs restored experiences around the learner's."""
    from ginko_commander import GinkoCommander

    survived, acknowledged, restored, served, lines = 0, 0, 0, 0, []
    with GinkoCommander(domain_id=domain, timeout=30.0) as c:
        for name in NODES:
            if name == 'ginko_learner':
                for action in ('move_right', 'move_up', 'move_left', 'move_down'):
                    c.execute(action, 25)
                world = c.get_world().configuration

                def caught_up() -> bool:
                    c.spin(0.1)
                    status = c.learner_status()
                    return status is not None and (status.last_episode, status.last_step) == (
                        world.episode, world.step)

                _wait(caught_up, 60)
                acknowledged = c.learner_status().experiences
            if name == 'ginko_recorder':
                time.sleep(3.0)  # older chunks are on disk (max_chunk_age 2 s)
            pid = up.session()['nodes'][name]['pid']
            os.kill(pid, signal.SIGKILL)
            back = _wait(lambda: up.session()['nodes'][name]['pid'] != pid, 60)
            answers = {
                'ginko_sim': lambda: c.get_world().success,
                'ginko_learner': lambda: c.get_model().success,
                'ginko_planner': lambda: 'no model' not in c.plan(
                    [8.0, 8.0], [9.5, 9.5], [1.0, 1.0]).message,
                'ginko_recorder': lambda: _recorder_records(c, up.out / 'bag'),
            }.get(name, lambda: up.session()['nodes'][name]['restarts'] >= 1)
            ok = back and _wait(answers, 60)
            if name == 'ginko_learner' and ok:  # the memory it serves, not its own word
                served = c.get_model().model.experiences
            survived += ok
            lines.append(f'{name}: {"restarted and answering" if ok else "NOT back"}')
            time.sleep(2.0)  # readers and writers of the restarted node match again
    log = (up.out / 'logs' / 'ginko_learner.log').read_text()
    found = re.findall(r'restored (\d+) experiences', log)
    restored = int(found[-1]) if found else 0
    from ginko_learner.journal import read_journal
    journalled = sum(1 for e in read_journal(up.out / 'memory' / 'experiences.jsonl')
                     if not isinstance(e, dict))
    return {'faults_injected': len(NODES), 'faults_survived': survived,
            'experiences_served': served, 'experiences_journalled': journalled,
            'experiences_acknowledged': acknowledged, 'experiences_restored': restored,
            'lines': lines}


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    sys.path.insert(0, str(HERE))
    import reliability_hostile  # bench/reliability_hostile.py: issue 17's phases
    with tempfile.TemporaryDirectory(prefix='ginko-reliability-') as tmp:
        work = Path(tmp)
        up = Up(args.domain, work / 'run')
        try:
            up.wait_ready()
            bad = bad_inputs(args.domain, args.fuzz)
            deaths = up.restarts()
            fault = faults(up, args.domain)
            hostile = {**reliability_hostile.false_experiences(args.domain),
                       **reliability_hostile.flood(up, args.domain, args.flood_seconds),
                       **reliability_hostile.corrupt_chunks(work),
                       **reliability_hostile.hung_nodes(up)}
        finally:
            rc = up.stop()
        import recorder  # bench/recorder.py: the same live stream measurement
        (work / 'stream').mkdir()
        stream = recorder.live(args.seconds, args.rate, args.domain + 1, work / 'stream', None)

    figures = {
        'bad_inputs_tried': bad['malformed'], 'bad_inputs_malformed': bad['malformed'],
        'bad_inputs_answered': bad['malformed_answered'],
        'valid_requests': bad['valid'], 'valid_requests_right': bad['valid_right'],
        'odd_requests': bad['odd'], 'odd_requests_right': bad['odd_right'],
        'plans_checked': bad['plans_checked'], 'node_deaths': deaths,
        'faults_injected': fault['faults_injected'], 'faults_survived': fault['faults_survived'],
        'experiences_acknowledged': fault['experiences_acknowledged'],
        'experiences_restored': fault['experiences_restored'],
        'experiences_served_after_restart': fault['experiences_served'],
        'experiences_journalled': fault['experiences_journalled'],
        'messages_published': stream['published'], 'messages_recorded': stream['recorded'],
        'fuzz_requests_per_s': bad['fuzz_rate'], 'up_exit_code': rc,
        **{k: v for k, v in hostile.items() if not isinstance(v, dict)}}
    rows = [
        ('bad requests on every service and the action', bad['interface_tried'],
         bad['interface_answered'], 'answered success: false with a message'),
        ('malformed requests (every interface, then /ginko/plan)', bad['malformed'],
         bad['malformed_answered'], 'answered success: false with a message'),
        ('valid /ginko/plan requests', bad['valid'], bad['valid_right'],
         'answered; every plan an OQB chain from the start into the goal on the model'),
        ('odd /ginko/plan requests (legal, e.g. a start outside the room)', bad['odd'],
         bad['odd_right'], f'{bad["fuzz_lost"]} lost, {bad["fuzz_wrong"]} wrong of all '
                           f'{bad["fuzz_sent"]}, {bad["fuzz_rate"]} requests/s'),
        ('node deaths caused by bad input', '', deaths, 'restarts after the bad inputs'),
        ('SIGKILL of each node in turn', fault['faults_injected'], fault['faults_survived'],
         'restarted by up and answering'),
        ('experiences acknowledged / restored by the learner',
         fault['experiences_acknowledged'], fault['experiences_restored'], 'journal'),
        (f'{args.rate:.0f} Hz stream for {args.seconds:.0f} s: published / recorded',
         stream['published'], stream['recorded'], f'{stream["lost"]} lost'),
        ('fake steps beside the simulator: sent / learned', hostile['false_experiences_sent'],
         hostile['false_experiences_learned'], f'{hostile["false_experiences_refused"]} refused'),
        (f'command flood ({hostile["flood_rate_hz"]} Hz, distinct sources): steps / unreported',
         hostile['flood_steps'], hostile['gaps_unreported'],
         f'max node RSS {hostile["max_node_rss_mb"]} MB {hostile["node_rss_mb"]}'),
        ('chunks with a flipped bit: injected / detected', hostile['corrupt_chunks_injected'],
         hostile['corrupt_chunks_detected'], 'chunk CRC'),
        ('SIGSTOP of each node in turn: stopped / restarted', hostile['hung_nodes_injected'],
         hostile['hung_nodes_restarted'], f'noticed after {hostile["hung_noticed_s"]} s'),
    ]
    print(f'{"what":58} {"tried":>8} {"ok":>8}  note')
    for what, a, b, note in rows:
        print(f'{what:58} {a!s:>8} {b!s:>8}  {note}')
    for line in fault['lines']:
        print(f'  {line}')
    print(f'scripts/ginko up exited with {rc}')
    helpers = {'scripts/ginko up': rc, 'fuzz_client.py': bad['fuzz_exit']}
    failed = {k: v for k, v in helpers.items() if v != 0}
    for what, code in failed.items():
        print(f'FAILED: {what} exited with {code}')
    print(json.dumps(figures))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
