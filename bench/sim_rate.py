#!/usr/bin/env python3
"""Benchmark ginko_sim: lock-step steps per second of the pure simulator and of the node over ROS.

Measured in one run, on the same seeded random wander:

1. Pure: ``Simulator.step(name)`` (the public API, returns a numpy configuration) and the
   node's fast path ``Simulator.step_index(i)``, in this process.
2. Node: ``python -m ginko_sim.sim_node`` in another process, driven in lock-step from this one
   with :class:`ginko_sim.client.SimClient` (publish an ActionCommand, wait for its
   Configuration, repeat). Every configuration received is checked against the pure simulator
   replaying the same commands: the node must match it bit for bit.
3. Limit: a bare ping-pong process (one Configuration back per ActionCommand, same QoS and
   executor, no physics, no ExecutedAction) driven by the same client code, once with Python
   messages and once with raw CDR in and out, as the node takes and writes them; the better of
   the two is the limit (``ratio_to_best_limit``, issue 16 item 4).

Node and ping-pongs alternate for ``--rounds`` rounds; medians are reported. Processes are
started here and stopped by PID with SIGTERM. Prints a table; the last line is one JSON object
with ``pure_steps_per_s``, ``node_steps_per_s`` and ``ratio`` (node over pure), plus the
ping-pong figure and ``node_vs_pingpong``.

Usage: ``python bench/sim_rate.py [--world default] [--node-steps 5000] [--domain 190]``
with ``ginko_sim`` and ``ginko_msgs`` importable (a sourced workspace, or ``PYTHONPATH``).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from typing import Any, Sequence

PONG_CODE = r"""
import rclpy
from ginko_msgs.msg import ActionCommand, Configuration
from ginko_msgs.srv import ExecuteAction, GetWorld, Reset
from ginko_ros.qos import STREAM as STREAM_QOS
from ginko_sim.sim_node import (ACTION_COMMAND_TOPIC, CONFIGURATION_TOPIC, EXECUTE_SERVICE,
                                GET_WORLD_SERVICE, RESET_SERVICE, make_executor)

import sys
import time
from ginko_ros.cdr import ConfigurationEncoder

RAW = len(sys.argv) > 1 and sys.argv[1] == 'raw'  # raw CDR at both ends, as the node takes them
rclpy.init()
node = rclpy.create_node('ginko_sim_pong')
msg = Configuration(names=['x', 'y'], values=[0.0, 0.0])
pub = node.create_publisher(Configuration, CONFIGURATION_TOPIC, STREAM_QOS)
encoder = ConfigurationEncoder(['x', 'y'], '')


def on_command(command):
    msg.step += 1
    if RAW:
        pub.publish(encoder.encode(step=msg.step, values=(0.0, 0.0), episode=0,
                                   nanoseconds=time.time_ns()))
    else:
        pub.publish(msg)


def on_reset(request, response):
    response.success = True
    response.configuration = msg
    return response


node.create_subscription(ActionCommand, ACTION_COMMAND_TOPIC, on_command, STREAM_QOS, raw=RAW)
node.create_service(Reset, RESET_SERVICE, on_reset)
node.create_service(GetWorld, GET_WORLD_SERVICE, lambda request, response: response)
node.create_service(ExecuteAction, EXECUTE_SERVICE, lambda request, response: response)
executor = make_executor(node.context)
executor.add_node(node)
try:
    while node.context.ok():
        executor.spin_once(timeout_sec=0.5)
except Exception:
    pass
finally:
    rclpy.try_shutdown()
"""

NODE_PROFILE_CODE = r"""
import cProfile, sys
from ginko_sim import sim_node
profile = cProfile.Profile()
profile.enable()
try:
    code = sim_node.main([])
finally:
    profile.disable()
    profile.dump_stats(sys.argv[1])
sys.exit(code)
"""


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--world', default='default', help='world name or path (default)')
    parser.add_argument('--pure-steps', type=int, default=100_000,
                        help='steps per pure run (default 100000)')
    parser.add_argument('--node-steps', type=int, default=5000,
                        help='lock-step steps per node or ping-pong round (default 5000)')
    parser.add_argument('--warmup', type=int, default=300, help='untimed steps per round')
    parser.add_argument('--rounds', type=int, default=2, help='alternating rounds (default 2)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random wander')
    parser.add_argument('--domain', type=int, default=190, help='ROS_DOMAIN_ID (default 190)')
    parser.add_argument('--profile', action='store_true',
                        help='cProfile the driving loop of the last node round')
    parser.add_argument('--profile-node', metavar='FILE', default=None,
                        help='run the node under cProfile and write its stats to FILE')
    return parser.parse_args(argv)


def _wander(n: int, actions: Sequence[str], seed: int) -> list[str]:
    """A seeded random wander over the world's actions (the paper's experiment)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    return [actions[i] for i in rng.integers(0, len(actions), n)]


def _measure_pure(world: Any, actions: list[str], repeats: int = 3) -> tuple[float, float]:
    """Median steps/s of ``step(name)`` and of ``step_index(i)`` over ``repeats`` runs."""
    from ginko_sim.physics import Simulator

    api, fast = [], []
    for _ in range(repeats):
        sim = Simulator(world)
        step = sim.step
        start = time.perf_counter()
        for action in actions:
            step(action)
        api.append(len(actions) / (time.perf_counter() - start))
        sim = Simulator(world)
        indices = [sim.action_index(a) for a in actions]
        step_index = sim.step_index
        start = time.perf_counter()
        for index in indices:
            step_index(index)
        fast.append(len(indices) / (time.perf_counter() - start))
    return statistics.median(api), statistics.median(fast)


def _start(argv: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def _stop(process: subprocess.Popen) -> int:
    """SIGTERM by PID, then wait; a process that hangs is killed (and reported)."""
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
    return process.returncode


def _drive(process: subprocess.Popen, domain: int, warmup: list[str], timed: list[str],
           profile: bool) -> tuple[float, list[list[float]]]:
    """Lock-step ``timed`` commands after a reset; returns steps/s and the values received."""
    import rclpy

    from ginko_sim.client import SimClient
    from ginko_sim.sim_node import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('ginko_sim_bench', context=context,
                             start_parameter_services=False)
    executor = make_executor(context)
    executor.add_node(node)
    try:
        client = SimClient(node, executor, source='bench', timeout_sec=20.0,
                           track_executed=False)
        try:
            client.wait_for_simulator(timeout_sec=30.0)
        except Exception:
            if process.poll() is not None:
                raise RuntimeError(f'process exited with {process.returncode}: '
                                   f'{process.stderr.read()}') from None
            raise
        client.reset()
        for action in warmup:
            client.step(action)
        client.reset()
        step = client.step
        values: list[list[float]] = []
        append = values.append
        profiler = None
        if profile:
            import cProfile
            profiler = cProfile.Profile()
            profiler.enable()
        start = time.perf_counter()
        for action in timed:
            append(step(action).values.tolist())
        elapsed = time.perf_counter() - start
        if profiler is not None:
            import pstats
            profiler.disable()
            pstats.Stats(profiler).sort_stats('tottime').print_stats(15)
        return len(timed) / elapsed, values
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def _expected(world: Any, warmup: list[str], timed: list[str]) -> list[list[float]]:
    """What the node must publish: the pure simulator replaying the same session."""
    from ginko_sim.physics import Simulator

    sim = Simulator(world)
    sim.reset()
    for action in warmup:
        sim.step(action)
    sim.reset()
    return [sim.step(action).tolist() for action in timed]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; 1 when the node disagreed with the pure simulator or exited badly."""
    args = _parse_args(argv)
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env = dict(os.environ, PYTHONUNBUFFERED='1')

    from ginko_sim.world import load_world

    world = load_world(args.world)
    pure_api, pure_fast = _measure_pure(world, _wander(args.pure_steps, world.action_names,
                                                       args.seed))
    warmup = _wander(args.warmup, world.action_names, args.seed + 1)
    timed = _wander(args.node_steps, world.action_names, args.seed + 2)
    expected = _expected(world, warmup, timed)

    node_rates: list[float] = []
    pong_rates: list[float] = []
    raw_rates: list[float] = []
    exit_codes: list[int] = []
    mismatches = 0
    for round_index in range(args.rounds):
        last = round_index == args.rounds - 1
        if args.profile_node and last:
            node_argv = [sys.executable, '-c', NODE_PROFILE_CODE, args.profile_node]
        else:
            node_argv = [sys.executable, '-m', 'ginko_sim.sim_node']
        node_argv += ['--ros-args', '-p', f'world:={args.world}']
        node = _start(node_argv, env)
        try:
            rate, values = _drive(node, args.domain, warmup, timed, args.profile and last)
        finally:
            exit_codes.append(_stop(node))
        node_rates.append(rate)
        mismatches += sum(1 for got, want in zip(values, expected, strict=True)
                          if got != want)
        for raw, rates in ((False, pong_rates), (True, raw_rates)):
            pong = _start([sys.executable, '-c', PONG_CODE] + (['raw'] if raw else []), env)
            try:
                rates.append(_drive(pong, args.domain, warmup, timed, False)[0])
            finally:
                _stop(pong)

    node_rate = statistics.median(node_rates)
    pong_rate = statistics.median(pong_rates)
    raw_rate = statistics.median(raw_rates)
    best = max(pong_rate, raw_rate)
    rows = [
        ('pure Simulator.step(name)', args.pure_steps, pure_api),
        ('pure Simulator.step_index(i)', args.pure_steps, pure_fast),
        ('node over ROS, lock-step', args.node_steps, node_rate),
        ('bare ping-pong, messages', args.node_steps, pong_rate),
        ('bare ping-pong, raw CDR', args.node_steps, raw_rate),
    ]
    print(f'ginko_sim lock-step rate, world {world.name!r}, domain {args.domain}, '
          f'{args.rounds} rounds (median)')
    print(f'{"what":<32} {"steps":>8} {"steps/s":>11} {"/ pure":>8} {"/ best pp":>10}')
    for name, steps, rate in rows:
        print(f'{name:<32} {steps:>8} {rate:>11,.0f} {rate / pure_api:>8.4f} '
              f'{rate / best:>10.2f}')
    print(f'node rounds: {", ".join(f"{r:,.0f}" for r in node_rates)} steps/s; ping-pong '
          f'rounds: {", ".join(f"{r:,.0f}" for r in pong_rates)}; raw: '
          f'{", ".join(f"{r:,.0f}" for r in raw_rates)}')
    print(f'node configurations equal to the pure simulator: '
          f'{args.rounds * len(timed) - mismatches}/{args.rounds * len(timed)}; '
          f'node exit codes on SIGTERM: {exit_codes}; target node >= 2,000 steps/s: '
          f'{"met" if node_rate >= 2000 else "NOT met"}')
    result = {
        'pure_steps_per_s': round(pure_api, 1),
        'node_steps_per_s': round(node_rate, 1),
        'ratio': round(node_rate / pure_api, 5),
        'pure_fast_steps_per_s': round(pure_fast, 1),
        'pingpong_steps_per_s': round(pong_rate, 1),
        'node_vs_pingpong': round(node_rate / pong_rate, 3),
        'pingpong_raw_steps_per_s': round(raw_rate, 1),
        'ratio_to_best_limit': round(node_rate / best, 3),
        'world': world.name,
        'node_steps': args.node_steps,
        'rounds': args.rounds,
        'mismatches': mismatches,
        'node_exit_codes': exit_codes,
    }
    print(json.dumps(result))
    return 0 if mismatches == 0 and all(code == 0 for code in exit_codes) else 1


if __name__ == '__main__':
    sys.exit(main())
