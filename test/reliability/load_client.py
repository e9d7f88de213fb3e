"""Many /ginko/plan clients at once: one node per thread, each with its own executor.

Usage: load_client.py DOMAIN [--clients 50] [--requests 40] [--seed S] [--timeout 60] [--depth D]

Every thread makes its node, waits for /ginko/plan, waits for the others (a barrier), then sends
its valid requests (random goals, explicit starts) one after the other, spinning its own
SingleThreadedExecutor with spin_once until each answer comes. A request not answered within
--timeout seconds is lost (never sent again). Prints one JSON line with the totals, every lost
or wrong answer and each client's counts.

--depth: the history depth of every client's QoS (default 0: rclpy's services default, 10).
With Fast DDS every client of a service receives every answer and keeps the one for itself
when it takes them, so with many busy clients a depth of 10 lets the others' answers push a
client's own answer out of its history before its thread takes it (measured: 5 to 10 % of the
answers of 8 to 20 such clients, with any server).
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import rclpy
from ginko_msgs.srv import Plan
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from fuzz_client import Fuzzer, describe  # this folder is on sys.path when run as a script


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('domain', type=int)
    parser.add_argument('--clients', type=int, default=50)
    parser.add_argument('--requests', type=int, default=40)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--timeout', type=float, default=60.0)
    parser.add_argument('--depth', type=int, default=0,
                        help='history depth of the clients\' QoS (0: the services default, 10)')
    args = parser.parse_args()

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain,
               signal_handler_options=SignalHandlerOptions.NO)
    qos = {}
    if args.depth:
        qos['qos_profile'] = QoSProfile(depth=args.depth, history=HistoryPolicy.KEEP_LAST,
                                        reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.VOLATILE)
    barrier = threading.Barrier(args.clients, timeout=120.0)
    lock = threading.Lock()
    results: dict[int, dict] = {}
    problems: list[dict] = []

    def run_client(i: int) -> None:
        record = {'sent': 0, 'answered': 0, 'success': 0, 'lost': 0, 'max_latency': 0.0,
                  'error': None}
        results[i] = record
        node = executor = None
        try:
            node = rclpy.create_node(f'ginko_load_client_{i}', context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            client = node.create_client(Plan, '/ginko/plan', **qos)
            if not client.wait_for_service(timeout_sec=60.0):
                raise RuntimeError('/ginko/plan not available in 60 s')
            fuzzer = Fuzzer(args.seed * 1000 + i)
            barrier.wait()
            for n in range(args.requests):
                fields = fuzzer.valid()
                if not fields['start']:
                    fields['start'] = fuzzer.free_point()
                sent_at = time.monotonic()
                future = client.call_async(Plan.Request(**fields))
                record['sent'] += 1
                while not future.done() and time.monotonic() - sent_at < args.timeout:
                    executor.spin_once(timeout_sec=0.05)
                latency = time.monotonic() - sent_at
                response = future.result() if future.done() else None
                if response is None:
                    client.remove_pending_request(future)
                    record['lost'] += 1
                    with lock:
                        problems.append({'client': i, 'request': n, 'problem': 'lost',
                                         'after_s': round(latency, 2),
                                         'fields': describe(fields)})
                    continue
                record['answered'] += 1
                record['max_latency'] = max(record['max_latency'], round(latency, 4))
                if response.success and list(response.start) == list(fields['start']):
                    record['success'] += 1
                else:
                    with lock:
                        problems.append({'client': i, 'request': n, 'problem': 'wrong',
                                         'success': response.success,
                                         'message': response.message[:300],
                                         'start': list(response.start),
                                         'fields': describe(fields)})
        except Exception as err:  # noqa: BLE001 - reported, the test fails on it
            record['error'] = f'{type(err).__name__}: {err}'
            barrier.abort()
        finally:
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()

    started = time.monotonic()
    threads = [threading.Thread(target=run_client, args=(i,), daemon=True)
               for i in range(args.clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    seconds = time.monotonic() - started
    totals = {key: sum(r[key] for r in results.values())
              for key in ('sent', 'answered', 'success', 'lost')}
    print(json.dumps({
        'clients': args.clients, 'requests_per_client': args.requests, **totals,
        'seconds': round(seconds, 3),
        'max_latency': max((r['max_latency'] for r in results.values()), default=None),
        'errors': {i: r['error'] for i, r in results.items() if r['error']},
        'problems': problems[:60],
        'per_client': {i: results[i] for i in sorted(results)}}), flush=True)
    rclpy.try_shutdown(context=context)
    return 0


if __name__ == '__main__':
    sys.exit(main())
