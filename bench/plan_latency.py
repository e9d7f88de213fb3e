#!/usr/bin/env python3
"""/ginko/plan latency on a learned model of 500+ regions, server side and end to end, beside a
bare rclpy service round trip between two processes (the limit a service works against).

The model is learned offline with the pure modules (``RegionMemory`` fed by the paper's random
wander in ``ginko_sim.physics.Simulator``), in a world with enough structure for that many
regions: the default world's 10 x 10 room and robot with a 3 x 3 grid of 0.5 x 0.5 pillars
(``--pillars``, every 2.5 m) instead of obstacles A and B; the default world itself levels off
near 60 regions in 20,000 steps. The wander goes on until the model holds ``--min-regions``
regions (about 150,000 steps, 8 s, for 500).

A real ``python -m ginko_planner.planner_node`` process is started on a private domain; this
process publishes the model on /ginko/model with the planner's latched QoS (transient local,
reliable, depth 1), waits until the planner answers with it, and then calls /ginko/plan
``--requests`` times with explicit starts and goals (``--goal-size`` boxes) drawn from a seeded
RNG over the room, so no simulator is needed. The client is a single-threaded executor looped
with ``spin_once`` until each future is done. The first request with the model builds the
planner's PlanningModel and is reported apart. The peer: a bare rclpy ``std_srvs/Trigger``
server process (single-threaded ``spin_once`` loop) called the same number of times by the same
client loop; beside it, for the diagnosis only, the same server on planner_node's executor
(``MultiThreadedExecutor(num_threads=4)``). Plan and bare calls alternate in blocks of
``--block`` calls, so load changes on this shared machine hit both alike. ``--profile FILE``
runs the planner's /ginko/plan callback under cProfile and prints where its time goes.

After the processes have stopped, the same requests are planned in this process with ``plan``
as the node calls it, once with the compiled search (``ginko_planner/src/oqb_native.c``) and
once with the Python search it mirrors (the peer), alternating in blocks, and the two answers
are compared request by request.

Targets (issue 9): server side (the response's ``planning_time_ms``) p50 <= 1 ms and p99 <= 5
ms; end to end p50 within 2x of the bare round trip.

``--world ranges`` (issue 19, item 7) plans on a learned six-sensor model instead: the ``ranges``
world (x, y and the four compass ranges; every move changes three sensors) learned from its own
initial model (``ginko_learner/config/initial_model_ranges.yaml``) over ``--steps`` wander steps;
starts are the world's readings at random free positions, goals ``--goal-size`` boxes in x, y
with the other bounds infinite (as a user gives them), and every fourth a box in all six sensors
(the ranges of a random free position, plus or minus ``--goal-size``/2). The search there is the
Python A* one (``Plan.search``: the compiled search is the two-sensor one). Targets: server p50
<= 2 ms and p99 <= 10 ms.

Usage (in the project environment, e.g. after ``eval "$(scripts/ginko env)"``):
    bench/plan_latency.py [--requests 2000] [--min-regions 500] [--domain 121] [--seed 0]
The last line is one JSON object: server_p50_ms, server_p99_ms, e2e_p50_ms, bare_rclpy_p50_ms,
ratio (e2e p50 over bare p50), regions, requests, compiled_search, inproc_compiled_p50_ms,
inproc_python_p50_ms, inproc_same_plans.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchkit import (BARE_SERVER, BenchError, BenchNode, acquire_domain, check_domain,
                      check_modules, die_with_parent, stop_on_signals)

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
PROG = 'plan_latency'



PROFILED_PLANNER = r"""
import cProfile, sys
from ginko_planner import planner_node
profile = cProfile.Profile()
serve = planner_node.PlannerNode._plan


def _plan(self, request, response):  # callbacks of /ginko/plan run one at a time
    return profile.runcall(serve, self, request, response)


planner_node.PlannerNode._plan = _plan
try:
    code = planner_node.main([])
finally:
    profile.dump_stats(sys.argv[1])
sys.exit(code)
"""


class Processes:
    """The processes this bench starts; ``stop_all`` ends each by PID (SIGTERM, then SIGKILL)."""

    def __init__(self, logs: Path) -> None:
        self.logs = logs
        self.started: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, argv: list[str], env: dict[str, str]) -> subprocess.Popen:
        log = open(self.logs / f'{name}.log', 'w')
        try:
            process = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                       stdin=subprocess.DEVNULL, start_new_session=True,
                                       preexec_fn=die_with_parent)
        finally:
            log.close()
        self.started.append((name, process))
        return process

    def check(self) -> None:
        for name, process in self.started:
            if process.poll() is not None:
                raise BenchError(f'{name} exited with code {process.returncode}; see '
                                 f'{self.logs / (name + ".log")}')

    def stop_all(self) -> dict[str, int]:
        codes = {}
        for _, process in self.started:
            if process.poll() is None:
                os.kill(process.pid, signal.SIGTERM)
        for name, process in self.started:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.kill(process.pid, signal.SIGKILL)
                process.wait()
            codes[name] = process.returncode
        self.started.clear()
        return codes


# ------------------------------------------------------------------------------ the model


def pillars_world(pitch: float, size: float):
    """The default world with a grid of square pillars instead of obstacles A and B."""
    import yaml

    from ginko_sim.world import World, resolve_world
    data = yaml.safe_load(resolve_world('default').read_text(encoding='utf-8'))
    lo, hi = data['room']['lower'], data['room']['upper']
    obstacles = []
    x = lo[0] + pitch
    while x + size <= hi[0] - pitch / 2:
        y = lo[1] + pitch
        while y + size <= hi[1] - pitch / 2:
            obstacles.append({'name': f'P{len(obstacles)}', 'lower': [x, y],
                              'upper': [x + size, y + size]})
            y += pitch
        x += pitch
    data['name'] = 'pillars'
    data['obstacles'] = obstacles
    return World.from_dict(data, source='bench/plan_latency.py pillars')


def learn_model(world, min_regions: int, max_steps: int, seed: int):
    """Wander until the memory holds ``min_regions`` regions (or ``max_steps`` steps, when
    ``min_regions`` is 0); (memory, steps, seconds)."""
    from ginko_learner.initial_model import initial_model_path_for_world, load_initial_model
    from ginko_learner.memory import RegionMemory
    from ginko_monitor.explorer import Wanderer
    from ginko_sim.physics import Simulator
    sim = Simulator(world, seed=seed)
    initial = load_initial_model(initial_model_path_for_world(world.name))
    memory = RegionMemory(initial.sensors, initial)
    wanderer = Wanderer(list(sim.action_names), seed=seed, max_hold=10)
    x = sim.configuration()
    steps = 0
    t = time.perf_counter()
    while memory.n_regions() < min_regions or (not min_regions and steps < max_steps):
        if steps >= max_steps:
            raise BenchError(f'the wander learned only {memory.n_regions()} regions in '
                             f'{max_steps} steps; raise --max-steps or lower --min-regions')
        action = wanderer.next_action()
        y = sim.step(action)
        memory.observe(x, action, y)
        x = y
        steps += 1
    return memory, steps, time.perf_counter() - t


def model_msg(memory):
    """The Model message the learner node publishes for this memory."""
    from ginko_learner.conversions import region_to_msg
    from ginko_msgs.msg import Model as ModelMsg
    known = memory.known_box()
    msg = ModelMsg(
        sensor_names=list(memory.sensor_names), actions=list(memory.actions),
        regions=[region_to_msg(r) for r in memory.regions()],
        known_lower=list(known.lower) if known else [],
        known_upper=list(known.upper) if known else [],
        experiences=memory.experiences, misclassifications=memory.misclassifications,
        repartitions=memory.repartitions, repartitioning=memory.repartitioning,
        consistency=memory.consistency, boundary=memory.boundary, version=memory.version)
    msg.header.frame_id = 'world'
    return msg


def plan_requests(world, n: int, goal_size: float, seed: int) -> list:
    """``n`` Plan requests: starts uniform over the room, goal boxes of ``goal_size`` in it."""
    import numpy as np

    from ginko_msgs.srv import Plan
    rng = np.random.default_rng(seed)
    lo = np.array(world.room.lower, dtype=float)
    hi = np.array(world.room.upper, dtype=float)
    out = []
    for _ in range(n):
        goal_lo = rng.uniform(lo, hi - goal_size)
        start = rng.uniform(lo, hi)
        out.append(Plan.Request(goal_lower=goal_lo.tolist(),
                                goal_upper=(goal_lo + goal_size).tolist(),
                                start=start.tolist()))
    return out


def sensor_requests(world, n: int, goal_size: float, seed: int) -> list:
    """``n`` Plan requests on a world with more sensors than x, y (``ranges``): starts and the
    six-sensor goals are the world's readings at random free positions; goals are boxes in x, y
    (other bounds infinite), every fourth one a box in all sensors around a reading."""
    import numpy as np

    from ginko_msgs.srv import Plan
    from ginko_sim.errors import GinkoSimError
    from ginko_sim.physics import Simulator
    sim = Simulator(world, seed=seed, noise_scale=0.0)
    rng = np.random.default_rng(seed)
    lo = np.array(world.room.lower, dtype=float)
    hi = np.array(world.room.upper, dtype=float)
    dim = len(sim.sensor_names)
    x_index, y_index = sim.sensor_names.index('x'), sim.sensor_names.index('y')

    def reading() -> np.ndarray:
        while True:
            try:
                return sim.reset(rng.uniform(lo, hi).tolist())
            except GinkoSimError:
                continue  # inside an obstacle or too near a wall: draw again

    out = []
    for k in range(n):
        start = reading()
        if k % 4 == 3:
            around = reading()
            goal_lo, goal_hi = around - goal_size / 2, around + goal_size / 2
        else:
            corner = rng.uniform(lo, hi - goal_size)
            goal_lo, goal_hi = np.full(dim, -np.inf), np.full(dim, np.inf)
            goal_lo[[x_index, y_index]] = corner
            goal_hi[[x_index, y_index]] = corner + goal_size
        out.append(Plan.Request(goal_lower=goal_lo.tolist(), goal_upper=goal_hi.tolist(),
                                start=start.tolist()))
    return out


def inprocess(msg, requests: list, block: int) -> dict:
    """The same requests planned in this process with plan() as the node calls it, with the
    compiled search and with the Python one (``ginko_planner.oqb.native._oqb_native`` unset), in
    alternating blocks on one PlanningModel each; and whether the two give the same plans."""

    from ginko_learner.conversions import model_from_msg
    from ginko_planner import oqb
    from ginko_planner.errors import NoPlanError
    from ginko_planner.oqb import native

    model = model_from_msg(msg)
    nominal = oqb.nominal_behaviours(model)
    margin = oqb.step_length(model, nominal)
    compiled = native._oqb_native
    models = {'compiled': oqb.PlanningModel(model), 'python': oqb.PlanningModel(model)}
    times: dict[str, list[float]] = {'compiled': [], 'python': []}
    plans: dict[str, list] = {'compiled': [], 'python': []}
    tasks = [(tuple(r.start), oqb.goal_box(r.goal_lower, r.goal_upper)) for r in requests]
    try:
        for first in range(0, len(tasks), block):
            for name in ('compiled', 'python') if compiled is not None else ('python',):
                native._oqb_native = compiled if name == 'compiled' else None
                pm = models[name]
                for start, goal in tasks[first:first + block]:
                    t = time.perf_counter()
                    try:
                        result = oqb.plan(pm, start, goal, max_depth=24, max_nodes=20_000,
                                          optimistic=True, nominal=nominal, margin=margin,
                                          clearance=oqb.ROBUST_CLEARANCE_STEPS * margin)
                    except NoPlanError as err:
                        result = (err.reason, err.nodes_expanded)
                    times[name].append((time.perf_counter() - t) * 1e3)
                    plans[name].append(result)
    finally:
        native._oqb_native = compiled
    same = sum(a == b for a, b in zip(plans['compiled'], plans['python']))
    return {'times': times, 'same': same, 'compiled': compiled is not None}


# ------------------------------------------------------------------------------ the client


class Client(BenchNode):
    """One rclpy context and node of this process: calls in a ``spin_once`` loop."""

    def __init__(self, domain: int) -> None:
        super().__init__(domain, 'bench_plan_latency')

    def call(self, client, request, timeout: float):
        """(response or None when no answer came within ``timeout``, seconds)."""
        spin_once = self.executor.spin_once
        t = time.perf_counter()
        future = client.call_async(request)
        deadline = t + timeout
        while not future.done():
            left = deadline - time.perf_counter()
            if left <= 0:
                client.remove_pending_request(future)
                return None, time.perf_counter() - t
            spin_once(timeout_sec=min(left, 1.0))
        return future.result(), time.perf_counter() - t

    def wait_for(self, client, processes: Processes, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            processes.check()
            if time.monotonic() > deadline:
                raise BenchError(f'{client.srv_name} did not appear in {timeout:.0f} s')
            self.executor.spin_once(timeout_sec=0.1)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(end - time.monotonic(), 0.0))



def percentile(values: list[float], q: float) -> float:
    import numpy as np
    return float(np.percentile(values, q)) if values else float('nan')


def run(args: argparse.Namespace, processes: Processes) -> dict:
    from ginko_msgs.srv import Plan
    from std_srvs.srv import Trigger

    from ginko_planner.planner_node import LATCHED_QOS
    from ginko_msgs.msg import Model as ModelMsg

    if args.world == 'pillars':
        world = pillars_world(args.pillars, args.pillar_size)
        memory, steps, learn_s = learn_model(world, args.min_regions, args.max_steps, args.seed)
        requests = plan_requests(world, args.requests, args.goal_size, args.seed + 1)
    else:
        from ginko_sim.world import load_world
        world = load_world(args.world)
        memory, steps, learn_s = learn_model(world, 0, args.steps, args.seed)
        requests = sensor_requests(world, args.requests, args.goal_size, args.seed + 1)
    msg = model_msg(memory)

    env = {**os.environ, 'ROS_DOMAIN_ID': str(args.domain), 'PYTHONUNBUFFERED': '1'}
    planner_argv = [sys.executable, '-m', 'ginko_planner.planner_node']
    if args.profile:
        planner_argv = [sys.executable, '-c', PROFILED_PLANNER, str(Path(args.profile).resolve())]
    planner = processes.start('ginko_planner', planner_argv, env)
    bare = processes.start('bare_trigger_server',
                           [sys.executable, '-c', BARE_SERVER, '/bench/trigger', 'single'], env)
    processes.start('bare_trigger_server_mt',
                    [sys.executable, '-c', BARE_SERVER, '/bench/trigger_mt', 'multi'], env)
    client = Client(args.domain)
    try:
        publisher = client.node.create_publisher(ModelMsg, '/ginko/model', LATCHED_QOS)
        publisher.publish(msg)
        plan_client = client.node.create_client(Plan, '/ginko/plan')
        bare_client = client.node.create_client(Trigger, '/bench/trigger')
        mt_client = client.node.create_client(Trigger, '/bench/trigger_mt')
        for c in (plan_client, bare_client, mt_client):
            client.wait_for(c, processes, 60.0)

        # The first request that finds the model builds the PlanningModel (cold).
        deadline = time.monotonic() + 60.0
        while True:
            processes.check()
            response, e2e = client.call(plan_client, requests[0], args.timeout)
            if response is not None and not response.message.startswith('no model yet'):
                break
            if time.monotonic() > deadline:
                raise BenchError('the planner did not take the model from /ginko/model in 60 s')
            client.spin(0.05)
        cold = (response.planning_time_ms, e2e * 1e3)
        response, e2e = client.call(bare_client, Trigger.Request(), args.timeout)
        bare_cold = e2e * 1e3 if response is not None else float('nan')
        client.call(mt_client, Trigger.Request(), args.timeout)

        server, e2e_ms, bare_ms, overhead, mt_ms = [], [], [], [], []
        planned = optimistic = no_plan = lost = bare_lost = 0
        search = ''  # what the planner says it runs
        trigger = Trigger.Request()
        for first in range(0, len(requests), args.block):
            processes.check()
            block = requests[first:first + args.block]
            for _ in block:
                response, seconds = client.call(bare_client, trigger, args.timeout)
                if response is None:
                    bare_lost += 1
                else:
                    bare_ms.append(seconds * 1e3)
                response, seconds = client.call(mt_client, trigger, args.timeout)
                if response is None:
                    bare_lost += 1
                else:
                    mt_ms.append(seconds * 1e3)
            for request in block:
                response, seconds = client.call(plan_client, request, args.timeout)
                if response is None:
                    lost += 1
                    continue
                e2e_ms.append(seconds * 1e3)
                server.append(response.planning_time_ms)
                if response.success:
                    planned += 1
                    if '; search: ' in response.message:
                        search = response.message.rsplit('; search: ', 1)[1]
                    optimistic += response.message.startswith('optimistic:')
                else:
                    no_plan += 1
                overhead.append(seconds * 1e3 - response.planning_time_ms)
        processes.check()
    finally:
        client.close()
    codes = processes.stop_all()
    local = inprocess(msg, requests, args.block)  # after the processes: nothing competes
    return {'world': world, 'inprocess': local, 'regions': len(msg.regions), 'wander_steps': steps,
            'learn_s': learn_s, 'cold': cold, 'bare_cold': bare_cold, 'server': server,
            'e2e': e2e_ms, 'bare': bare_ms, 'overhead': overhead, 'bare_mt': mt_ms,
            'planned': planned, 'search': search,
            'optimistic': optimistic, 'no_plan': no_plan, 'lost': lost, 'bare_lost': bare_lost,
            'planner_pid': planner.pid, 'bare_pid': bare.pid, 'exit_codes': codes}


def check_setup() -> None:
    """One clear line when the project environment or a package is missing."""
    check_modules((('rclpy', 'rclpy (the ROS 2 wheels)'),
                   ('std_srvs.srv', 'std_srvs'),
                   ('ginko_msgs.srv', 'ginko_msgs (the built workspace)'),
                   ('ginko_planner.planner_node', 'ginko_planner'),
                   ('ginko_learner.memory', 'ginko_learner'),
                   ('ginko_sim.physics', 'ginko_sim'),
                   ('ginko_monitor.explorer', 'ginko_monitor')))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--requests', type=int, default=2000, help='timed plan requests')
    parser.add_argument('--min-regions', type=int, default=500,
                        help='learn until the model holds this many regions')
    parser.add_argument('--max-steps', type=int, default=1_000_000,
                        help='most wander steps to reach --min-regions')
    parser.add_argument('--pillars', type=float, default=2.5,
                        help='pitch of the pillar grid in the room (m)')
    parser.add_argument('--pillar-size', type=float, default=0.5, help='pillar side (m)')
    parser.add_argument('--goal-size', type=float, default=1.0, help='side of goal boxes (m)')
    parser.add_argument('--block', type=int, default=100,
                        help='plan and bare calls alternate in blocks of this many')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for one answer before counting it lost')
    parser.add_argument('--profile', metavar='FILE', default=None,
                        help='run the planner\'s /ginko/plan callback under cProfile, write '
                             'the stats to FILE and print the top functions (times inflate)')
    parser.add_argument('--world', default='pillars',
                        help="'pillars' (the 500-region two-sensor model) or a world name, "
                             "e.g. ranges (a learned six-sensor model)")
    parser.add_argument('--steps', type=int, default=20_000,
                        help='wander steps that learn the model of a named --world')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--domain', type=int, default=121, help='ROS_DOMAIN_ID (0..232)')
    args = parser.parse_args()
    if args.world != 'pillars':
        from ginko_sim.errors import GinkoSimError
        from ginko_sim.world import load_world
        try:
            load_world(args.world)
        except GinkoSimError as err:
            parser.error(f'--world: {err}')
    if args.requests < 1 or args.block < 1 or args.min_regions < 1:
        parser.error('--requests, --block and --min-regions must be >= 1')
    check_domain(parser, args.domain)
    stop_on_signals()
    logs = Path(tempfile.mkdtemp(prefix='ginko-plan-latency-'))
    processes = Processes(logs)
    lock = None
    failure = None
    try:
        check_setup()
        lock = acquire_domain(args.domain)
        r = run(args, processes)
    except BenchError as err:
        failure = (f'{PROG}: error: {err}', 2)
        if str(logs) not in str(err):  # keep the logs only when the message points to them
            shutil.rmtree(logs, ignore_errors=True)
    except KeyboardInterrupt:
        failure = (f'{PROG}: interrupted; every process it started was stopped', 130)
        shutil.rmtree(logs, ignore_errors=True)
    finally:
        processes.stop_all()
        if lock is not None:
            lock.close()
    if failure is not None:
        print(failure[0], file=sys.stderr)
        return failure[1]
    shutil.rmtree(logs, ignore_errors=True)

    if args.profile:
        import pstats
        print(f'cProfile of the planner\'s _plan over every request ({args.profile}), '
              'by internal time:')
        stats = pstats.Stats(args.profile)
        stats.sort_stats('tottime').print_stats(12)
        stats.sort_stats('cumulative').print_stats(12)
    server_p50, server_p99 = percentile(r['server'], 50), percentile(r['server'], 99)
    p50_target, p99_target = (1.0, 5.0) if args.world == 'pillars' else (2.0, 10.0)
    e2e_p50, e2e_p99 = percentile(r['e2e'], 50), percentile(r['e2e'], 99)
    bare_p50, bare_p99 = percentile(r['bare'], 50), percentile(r['bare'], 99)
    ratio = e2e_p50 / bare_p50
    world = r['world']

    def verdict(ok: bool) -> str:
        return 'pass' if ok else 'FAIL'

    print(f'/ginko/plan on a learned model of {r["regions"]} regions over '
          f'{len(world.sensors)} sensors ({world.name} world: {len(world.obstacles)} '
          f'{"pillars" if args.world == "pillars" else "obstacles"}, {r["wander_steps"]:,} '
          f'wander steps learned in {r["learn_s"]:.1f} s, seed {args.seed}); {args.requests} '
          f'requests, goals {args.goal_size:g} x {args.goal_size:g}'
          f'{" in x, y (every fourth in all sensors)" if args.world != "pillars" else ""}; '
          f'planner pid {r["planner_pid"]}, bare server pid {r["bare_pid"]}, domain '
          f'{args.domain}; search: {r["search"]}')
    print(f'{"what":<48} {"p50 ms":>8} {"p99 ms":>8} {"max ms":>8}  {"target":<24} result')
    rows = [('server side (planning_time_ms)', r['server'],
             f'p50 <= {p50_target:g}, p99 <= {p99_target:g}',
             verdict(server_p50 <= p50_target and server_p99 <= p99_target)),
            ('end to end, client in another process', r['e2e'],
             'p50 <= 2x bare p50', verdict(ratio <= 2.0)),
            ('  of which outside _plan (e2e - server)', r['overhead'], '', ''),
            ('bare rclpy Trigger round trip (the limit)', r['bare'], '', ''),
            ('  same, server on MultiThreadedExecutor(4)', r['bare_mt'], '', '')]
    for name, values, target, result in rows:
        print(f'{name:<48} {percentile(values, 50):>8.3f} {percentile(values, 99):>8.3f} '
              f'{max(values) if values else float("nan"):>8.3f}  {target:<24} {result}')
    print(f'{"e2e p50 / bare p50":<48} {ratio:>7.2f}x {"":>8} {"":>8}  {"<= 2x":<24} '
          f'{verdict(ratio <= 2.0)}')
    local = r['inprocess']
    for name, label in (('compiled', 'in-process plan(), compiled search'),
                        ('python', 'in-process plan(), Python search (the peer)')):
        values = local['times'][name]
        if values:
            print(f'{label:<48} {percentile(values, 50):>8.3f} {percentile(values, 99):>8.3f} '
                  f'{max(values):>8.3f}')
    if local['compiled']:
        speedup = percentile(local['times']['python'], 50) / \
            percentile(local['times']['compiled'], 50)
        print(f'compiled search: {speedup:.1f}x the Python search at p50; the same plan (or the '
              f'same reason for none) for {local["same"]} of {args.requests} requests')
    else:
        print('compiled search NOT BUILT (ginko_planner/src/oqb_native.c): the planner ran the '
              'Python search; install a C compiler and python3-dev and run scripts/ginko setup')
    print(f'server p50 {server_p50:.3f} ms: {verdict(server_p50 <= p50_target)} (<= '
          f'{p50_target:g} ms); server p99 {server_p99:.3f} ms: '
          f'{verdict(server_p99 <= p99_target)} (<= {p99_target:g} ms); e2e p99 '
          f'{e2e_p99:.3f} ms, bare p99 {bare_p99:.3f} ms')
    print(f'first request with the model (builds the PlanningModel): server '
          f'{r["cold"][0]:.1f} ms, end to end {r["cold"][1]:.1f} ms; first bare call '
          f'{r["bare_cold"]:.2f} ms')
    print(f'answers: {r["planned"]} planned ({r["optimistic"]} optimistic), {r["no_plan"]} no '
          f'plan, {r["lost"]} plan and {r["bare_lost"]} bare calls lost; exit codes on '
          f'SIGTERM: {r["exit_codes"]}')
    print(json.dumps({'world': args.world, 'sensors': len(world.sensors),
                      'server_p50_ms': round(server_p50, 4), 'server_p99_ms': round(server_p99, 4),
                      'e2e_p50_ms': round(e2e_p50, 4), 'bare_rclpy_p50_ms': round(bare_p50, 4),
                      'ratio': round(ratio, 3), 'regions': r['regions'],
                      'requests': args.requests, 'compiled_search': local['compiled'],
                      'inproc_compiled_p50_ms': round(percentile(
                          local['times']['compiled'], 50), 4) if local['compiled'] else None,
                      'inproc_python_p50_ms': round(percentile(local['times']['python'], 50),
                                                    4),
                      'inproc_same_plans': local['same'] if local['compiled'] else None}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
