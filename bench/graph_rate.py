#!/usr/bin/env python3
"""The paper's wander through the real node graph, beside the same run in one process and a bare
rclpy lock-step ping-pong between two processes (the limit a lock-step graph works against).

The limit is the ping-pong with rclpy's EventsExecutor at both ends, the executor the lock-step
pair of the graph (explorer and simulator) uses; the same ping-pong with the default
SingleThreadedExecutor is printed beside it, and the EventsExecutor ping-pong again with three
passive followers (reliable raw readers of both topics in their own processes, taking their
queues in batches every 10 ms, as the learner, monitor and recorder follow the graph's streams):
every reader of a topic costs its writer a delivery on the critical path of each step.

The graph runs as ``scripts/ginko run`` starts it (``--cpu-affinity auto``): on a machine of 2-3
cores the lock-step pair on one core and the other nodes on the rest (``GinkoSession``,
``lockstep_cpus``). Then the followed ping-pong is printed placed the same way, and the graph is
run a second time placed by the OS, so both placements stand beside their peers. Every figure
times the loop only (from the first message to the last answer): start-up and discovery are
left out, and the explorer process's whole time is printed apart.

The limit the graph is judged against (issue 16, item 4) is the best bare lock-step rclpy can do
under the same conditions: the ping-pong with messages and with raw (serialized) publish and
subscribe at both ends, as the graph's pair moves raw CDR, each unplaced and placed as the graph
(the pair on the graph's lock-step core); the graph and the peers alternate in ``--rounds``
rounds and every figure is the median over the rounds. Followed ping-pongs are shown beside
but never taken as the limit (they carry the graph's extra readers).

Run: scripts/ginko env-wrapped python, e.g.
`eval "$(scripts/ginko env)"; python bench/graph_rate.py`
Last line: one JSON object with graph_steps_per_s, inproc_steps_per_s, pingpong_steps_per_s,
pingpong_raw_steps_per_s, pingpong_single_steps_per_s, pingpong_followed_steps_per_s,
ratio_to_limit (graph over the unplaced message ping-pong, the earlier figure),
ratio_to_best_limit (graph over the best bare ping-pong, best_limit names it) and
ratio_to_followed; with a placed graph also pingpong_placed_steps_per_s,
pingpong_raw_placed_steps_per_s, pingpong_followed_placed_steps_per_s,
graph_unplaced_steps_per_s, ratio_unplaced_to_best_limit and graph_cpus.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
HERE = Path(__file__).resolve().parent

PINGPONG = r"""
import sys, time, rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt64
role, steps, kind = sys.argv[1], int(sys.argv[2]), sys.argv[3]
followers = int(sys.argv[4]) if len(sys.argv) > 4 else 0
raw = kind.endswith('_raw')  # serialized publish and subscribe at both ends, as the graph's pair
kind = kind[:-4] if raw else kind
rclpy.init()
node = Node('pp_' + role)
if kind == 'events':
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
else:
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
executor.add_node(node)
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
if role == 'follow':
    from rclpy.executors import SingleThreadedExecutor
    from ginko_ros.streams import take_queued
    follow_qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    subs = []
    def taken(data):
        pass
    def batch(data):
        take_queued([(s, taken) for s in subs])
    subs += [node.create_subscription(UInt64, t, batch, follow_qos, raw=True)
             for t in ('/pp/ping', '/pp/pong')]
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print('ready', flush=True)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            time.sleep(0.01)
    except Exception:  # shut down by SIGTERM (ExternalShutdownException): the end
        pass
elif role == 'pong':
    pub = node.create_publisher(UInt64, '/pp/pong', qos)
    node.create_subscription(UInt64, '/pp/ping', lambda m: pub.publish(m), qos, raw=raw)
    print('ready', flush=True)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except Exception:  # shut down by SIGTERM (ExternalShutdownException): the end
        pass
else:
    got = [0]
    pub = node.create_publisher(UInt64, '/pp/ping', qos)
    if raw:  # CDR of a UInt64: a 4-byte encapsulation header, then the value little-endian
        node.create_subscription(UInt64, '/pp/pong', lambda b: got.__setitem__(
            0, int.from_bytes(b[4:12], 'little')), qos, raw=True)
    else:
        node.create_subscription(UInt64, '/pp/pong', lambda m: got.__setitem__(0, m.data), qos)
    while (pub.get_subscription_count() < 1 + followers or node.count_publishers('/pp/pong') == 0
           or node.count_subscribers('/pp/pong') < 1 + followers):
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    msg = UInt64()
    t = time.perf_counter()
    for i in range(1, steps + 1):
        if raw:
            pub.publish(b'\x00\x01\x00\x00' + i.to_bytes(8, 'little'))
        else:
            msg.data = i
            pub.publish(msg)
        while got[0] != i:
            executor.spin_once(timeout_sec=1.0)
    print(steps / (time.perf_counter() - t), flush=True)
"""


def _on(cpus):
    """A Popen preexec_fn putting the process on ``cpus`` (None: anywhere)."""
    return None if cpus is None else (lambda: os.sched_setaffinity(0, cpus))


def pingpong(steps: int, domain: int, kind: str, followers: int = 0, cpus=None) -> float:
    """Steps/s of a bare lock-step ping-pong; ``kind``: the executor of both ends, 'events'
    (rclpy's EventsExecutor, as the explorer and the simulator use) or 'single';
    ``followers``: passive reader processes of both topics; ``cpus``: None, or (cores of the
    pair, cores of the followers) as ``GinkoSession`` places the graph."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    pair, rest = cpus if cpus is not None else (None, None)
    others = []
    try:
        for role in ['pong'] + ['follow'] * followers:
            others.append(subprocess.Popen([sys.executable, '-c', PINGPONG, role, '0', kind],
                                           env=env, stdout=subprocess.PIPE, text=True,
                                           preexec_fn=_on(pair if role == 'pong' else rest)))
            assert others[-1].stdout.readline().strip() == 'ready'
        out = subprocess.run([sys.executable, '-c', PINGPONG, 'ping', str(steps), kind,
                              str(followers)], env=env, capture_output=True, text=True,
                             timeout=600, check=True, preexec_fn=_on(pair))
        return float(out.stdout.strip().splitlines()[-1])
    finally:
        for process in others:
            process.terminate()
        for process in others:
            process.wait(timeout=10)


def inproc(steps: int, seed: int) -> float:
    """The same wander with the pure modules in one process: simulator, wanderer, memory."""
    from ginko_learner.initial_model import load_initial_model
    from ginko_learner.initial_model import default_initial_model_path
    from ginko_learner.memory import RegionMemory
    from ginko_monitor.explorer import Wanderer
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    sim = Simulator(load_world('default'), seed=seed)
    initial = load_initial_model(default_initial_model_path())
    memory = RegionMemory(initial.sensors, initial)
    wanderer = Wanderer(list(sim.action_names), seed=seed, max_hold=10)
    x = sim.configuration()
    t = time.perf_counter()
    for _ in range(steps):
        action = wanderer.next_action()
        y = sim.step(action)
        memory.observe(x, action, y)
        x = y
    return steps / (time.perf_counter() - t)


def graph(steps: int, seed: int, domain: int, record: bool, cpu_affinity: str = 'off') -> dict:
    """The wander through the real graph: explorer -> sim -> learner (+ recorder), lock-step;
    ``cpu_affinity`` as ``GinkoSession``'s ('auto' is what ``scripts/ginko run`` does)."""
    from ginko_commander import GinkoCommander, GinkoSession
    out = Path(tempfile.mkdtemp(prefix='ginko-graph-rate-'))
    session = GinkoSession(out=out, domain=domain, record=record, cpu_affinity=cpu_affinity)
    session.start()
    try:
        with GinkoCommander(domain_id=domain) as commander:
            t = time.perf_counter()
            run = subprocess.run(
                [sys.executable, '-m', 'ginko_monitor.explorer_node', '--ros-args',
                 '-p', f'steps:={steps}', '-p', f'seed:={seed}'],
                env=session.env, capture_output=True, text=True, timeout=3600,
                preexec_fn=session.preexec_fn('ginko_explorer'))
            process_s = time.perf_counter() - t
            if run.returncode != 0:
                raise RuntimeError(f'explorer failed: {run.stderr[-2000:]}')
            # The explorer times its own loop, from the first command to the last answer: the
            # span the ping-pong's figure covers too (both leave out start-up and discovery).
            timed = re.search(r'wandered (\d+) steps in ([0-9.]+) s', run.stderr + run.stdout)
            if timed is None or int(timed.group(1)) != steps:
                raise RuntimeError(f'the explorer did not report its wander: {run.stderr[-2000:]}')
            wander_s = float(timed.group(2))
            deadline = time.monotonic() + 120
            learned = 0
            while time.monotonic() < deadline:
                status = commander.learner_status(timeout=1.0)
                learned = status.experiences if status else 0
                if learned >= steps:
                    break
                commander.spin(0.1)
            caught_up_s = time.perf_counter() - t
    finally:
        session.stop()
    return {'steps_per_s': steps / wander_s, 'learned': learned, 'process_s': process_s,
            'learner_caught_up_s': caught_up_s - (process_s - wander_s), 'wander_s': wander_s,
            'out': str(out), 'cpus': session.cpus}


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    n = len(ordered)
    return ordered[n // 2] if n % 2 else 0.5 * (ordered[n // 2 - 1] + ordered[n // 2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--domain', type=int, default=230)
    parser.add_argument('--rounds', type=int, default=2,
                        help='rounds of graph and peers, alternating which goes first')
    parser.add_argument('--no-record', action='store_true')
    parser.add_argument('--cpu-affinity', choices=('auto', 'lockstep', 'off'), default='auto',
                        help="the graph's placement, as scripts/ginko run's option (default "
                             "auto, its default); a placed graph is run unplaced too")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f'--steps must be at least 1, got {args.steps}')
    if args.rounds < 1:
        parser.error(f'--rounds must be at least 1, got {args.rounds}')
    if not 1 <= args.domain <= 232:  # the ping-pongs run on the domain below the graph's
        parser.error(f'--domain must be 1..232 (Fast DDS limit; the ping-pongs use the one '
                     f'below), got {args.domain}')
    record = not args.no_record
    ppd = args.domain - 1
    from ginko_commander.session import lockstep_cpus  # the placement GinkoSession gives
    placed = lockstep_cpus(args.cpu_affinity, os.sched_getaffinity(0))
    pair = rest = None
    if placed is not None:
        pair, rest = (','.join(map(str, sorted(c))) for c in placed)
    peers = {  # name -> a thunk measuring it
        'pp_events': ('bare ping-pong, EventsExecutor, messages (the earlier limit)',
                      lambda: pingpong(args.steps, ppd, 'events')),
        'pp_events_raw': ('bare ping-pong, EventsExecutor, raw CDR at both ends',
                          lambda: pingpong(args.steps, ppd, 'events_raw')),
        'pp_single': ('bare ping-pong, SingleThreadedExecutor, messages',
                      lambda: pingpong(args.steps, ppd, 'single')),
        'pp_followed': ('EventsExecutor ping-pong + 3 passive followers, messages',
                        lambda: pingpong(args.steps, ppd, 'events', followers=3)),
    }
    if placed is not None:
        peers.update({
            'pp_events_placed': (f'bare ping-pong, EventsExecutor, messages, pair on core {pair}',
                                 lambda: pingpong(args.steps, ppd, 'events', cpus=placed)),
            'pp_events_raw_placed': (f'bare ping-pong, EventsExecutor, raw CDR, pair on core '
                                     f'{pair} (as the graph)',
                                     lambda: pingpong(args.steps, ppd, 'events_raw',
                                                      cpus=placed)),
            'pp_followed_placed': (f'  + 3 passive followers on {rest} (as the graph)',
                                   lambda: pingpong(args.steps, ppd, 'events', followers=3,
                                                    cpus=placed)),
        })
    graphs = {'graph': (f'GINKO graph (--cpu-affinity {args.cpu_affinity}'
                        + (f': pair on core {pair}, followers on {rest})' if placed else ')'),
                        lambda: graph(args.steps, args.seed, args.domain, record,
                                      args.cpu_affinity))}
    if placed is not None:
        graphs['graph_unplaced'] = ('GINKO graph placed by the OS (--cpu-affinity off)',
                                    lambda: graph(args.steps, args.seed, args.domain, record,
                                                  'off'))
    rates: dict[str, list[float]] = {key: [] for key in [*peers, *graphs]}
    last_graph = None
    for k in range(args.rounds):
        order = ([*graphs, *peers] if k % 2 else [*peers, *graphs])
        for key in order:
            if key in graphs:
                result = graphs[key][1]()
                rates[key].append(result['steps_per_s'])
                if key == 'graph':
                    last_graph = result
            else:
                rates[key].append(peers[key][1]())
    ip = inproc(args.steps, args.seed)
    med = {key: _median(values) for key, values in rates.items()}
    best_key = max(peers, key=lambda key: med[key] if 'followed' not in key else -1.0)
    best = med[best_key]
    g = med['graph']
    print(f'{args.steps} lock-step steps, seed {args.seed}, {args.rounds} rounds alternating '
          f'graph and peers; the graph: explorer <-> sim, followed by learner, monitor, '
          f'planner' + (', recorder' if record else '') + '; each figure times the loop only '
          '(start-up and discovery excluded); medians over the rounds [range]')
    names = {**{k: v[0] for k, v in peers.items()}, **{k: v[0] for k, v in graphs.items()}}
    width = max(len(name) for name in names.values())
    print(f'{"what":<{width}} {"steps/s":>9} {"range":>17} {"vs best":>8}')
    for key, name in names.items():
        lo, hi = min(rates[key]), max(rates[key])
        mark = '  <- best bare limit' if key == best_key else ''
        print(f'{name:<{width}} {med[key]:>9.0f} {f"[{lo:.0f}, {hi:.0f}]":>17} '
              f'{med[key] / best:>7.2f}x{mark}')
    print(f'{"pure modules in one process":<{width}} {ip:>9.0f}')
    print(f'target: the graph at least half of the best bare lock-step ping-pong: '
          f'{g / best:.2f} ({"met" if g / best >= 0.5 else "MISSED"})')
    print(f'explorer process {last_graph["process_s"]:.1f} s in all, of which the timed wander '
          f'{last_graph["wander_s"]:.1f} s (the rest: its start-up and discovery); learner '
          f'acknowledged {last_graph["learned"]} of {args.steps} experiences '
          f'{last_graph["learner_caught_up_s"] - last_graph["wander_s"]:.2f} s after the end')
    figures = {}
    if placed is not None:
        figures = {'pingpong_followed_placed_steps_per_s': round(med['pp_followed_placed'], 1),
                   'pingpong_placed_steps_per_s': round(med['pp_events_placed'], 1),
                   'pingpong_raw_placed_steps_per_s': round(med['pp_events_raw_placed'], 1),
                   'graph_unplaced_steps_per_s': round(med['graph_unplaced'], 1),
                   'ratio_unplaced_to_best_limit': round(med['graph_unplaced'] / best, 3),
                   'graph_cpus': [sorted(c) for c in placed]}
    print(json.dumps({'graph_steps_per_s': round(g, 1),
                      'inproc_steps_per_s': round(ip, 1),
                      'pingpong_steps_per_s': round(med['pp_events'], 1),
                      'pingpong_raw_steps_per_s': round(med['pp_events_raw'], 1),
                      'pingpong_single_steps_per_s': round(med['pp_single'], 1),
                      'pingpong_followed_steps_per_s': round(med['pp_followed'], 1),
                      'ratio_to_followed': round(g / med['pp_followed'], 3),
                      'ratio_to_limit': round(g / med['pp_events'], 3),
                      'ratio_to_best_limit': round(g / best, 3),
                      'best_limit': best_key, 'best_limit_steps_per_s': round(best, 1),
                      **figures, 'cpu_affinity': args.cpu_affinity, 'rounds': args.rounds,
                      'learned': last_graph['learned'], 'steps': args.steps}))


if __name__ == '__main__':
    main()
