"""Sends random malformed and valid /ginko/plan requests to a running graph, several in flight.

Usage: fuzz_client.py DOMAIN [--requests N] [--warmup W] [--in-flight K] [--seed S] [--goals G]

Each request has an expectation: ``fail`` (malformed: success false and a message), ``ok``
(valid: success true) or ``any`` (legal but odd, e.g. a start far outside the room: answered,
and a message when it fails). After the first W requests are answered it prints
``{"event": "warmup", ...}`` and waits for a line on stdin (the test reads the planner's memory
meanwhile); at the end it prints ``{"event": "done", ...}`` with every lost or wrong answer.
The done event counts each expectation apart (``by_expect``: sent, answered, lost, wrong per
``fail``, ``ok``, ``any``); --malformed M sends until M malformed requests went out (instead
of --requests). A request not answered within --timeout seconds is lost: it is never sent
again. Every successful answer's plan is checked against the model (/ginko/get_model,
fetched once: the graph is idle): a chain of OQBs from the start into the goal
(``plan_problem``).

--goals G draws valid goals from a pool of G (starts stay random): the planner caches what it
derived from each goal (ginko_planner.oqb: 64 goal trees, up to 200,000 swept OQBs per planning
model), so with every goal new its memory grows by design, some 4 KB per distinct goal.
"""
from __future__ import annotations

import argparse
import json
import math
import random
import string
import sys
import time

import rclpy
from ginko_msgs.srv import Plan
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

NAN, INF = math.nan, math.inf
ROOM = (0.0, 10.0)
OBSTACLES = (((3.0, 0.0), (4.0, 6.0)), ((6.0, 4.0), (7.0, 10.0)))  # the default world's
COSTS = ('', 'steps', 'expected_steps')
UINT32_MAX = 2**32 - 1


class Fuzzer:
    """Random requests: (kind, expectation, Plan.Request fields)."""

    def __init__(self, seed: int, goals: int = 0) -> None:
        self.rng = random.Random(seed)
        self.pool: list[tuple[list[float], list[float]]] = []
        self.pool = [self.goal() for _ in range(goals)]  # goals > 0: valid goals from a pool

    # -- valid parts ---------------------------------------------------------------------------
    def free_point(self) -> list[float]:
        r = self.rng
        while True:
            p = [r.uniform(0.3, 9.7), r.uniform(0.3, 9.7)]
            if not any(lo[0] - 0.3 <= p[0] <= hi[0] + 0.3 and lo[1] - 0.3 <= p[1] <= hi[1] + 0.3
                       for lo, hi in OBSTACLES):
                return p

    def goal(self) -> tuple[list[float], list[float]]:
        if self.pool:
            lower, upper = self.rng.choice(self.pool)
            return list(lower), list(upper)
        cx, cy = self.free_point()
        w, h = self.rng.uniform(0.1, 2.0), self.rng.uniform(0.1, 2.0)
        return [cx - w / 2, cy - h / 2], [cx + w / 2, cy + h / 2]

    def valid(self) -> dict:
        lower, upper = self.goal()
        fields = dict(goal_lower=lower, goal_upper=upper, start=self.free_point(),
                      cost=self.rng.choice(COSTS),
                      max_depth=self.rng.choice((0, 0, 0, 24, 100, 1000, UINT32_MAX)))
        if self.rng.random() < 0.03:
            fields['start'] = []  # the robot's configuration now, from the simulator
        return fields

    # -- malformed parts -----------------------------------------------------------------------
    def garbage_string(self) -> str:
        r = self.rng
        choice = r.randrange(6)
        if choice == 0:
            return r.choice(('Steps', 'STEPS', ' steps', 'steps ', 'expected-steps',
                             'expected_steps\n', 'step', 'fewest', 'none', 'null', '0',
                             'steps,expected_steps', '\tsteps'))
        if choice == 1:  # very long
            return r.choice(('steps', 'x', 'é', '\U0001f916')) * r.randrange(1_000, 60_000)
        if choice == 2:
            return ''.join(r.choice(string.printable) for _ in range(r.randrange(1, 200)))
        if choice == 3:  # any code point but NUL and lone surrogates
            return ''.join(chr(r.choice((r.randrange(1, 0xD800), r.randrange(0xE000, 0x110000))))
                           for _ in range(r.randrange(1, 50)))
        if choice == 4:
            return "'; DROP TABLE plans; --" + '%s%n' * r.randrange(1, 20)
        return '../' * r.randrange(1, 50) + 'etc/passwd'

    def garbage_floats(self, n: int) -> list[float]:
        r = self.rng
        pool = (NAN, INF, -INF, 0.0, -0.0, 5e-324, -5e-324, 1.7976931348623157e308,
                -1.7976931348623157e308, 1e-300, 1e300)
        return [r.choice(pool) if r.random() < 0.6 else r.uniform(-1e6, 1e6) for _ in range(n)]

    def malformed(self) -> tuple[str, dict]:
        r = self.rng
        fields = self.valid()
        if not fields['start']:
            fields['start'] = self.free_point()
        kind = r.choice(('goal_nan', 'goal_empty_at_infinity', 'goal_lower_above_upper',
                         'goal_wrong_dims', 'goal_mismatched_dims', 'goal_empty',
                         'goal_one_empty', 'start_nan', 'start_infinite', 'start_wrong_dims',
                         'start_garbage', 'cost_unknown', 'cost_unknown_long',
                         'goal_garbage_wrong_dims', 'two_faults'))
        if kind == 'two_faults':
            first, second = r.sample(('goal_nan', 'goal_lower_above_upper', 'start_nan',
                                      'cost_unknown', 'goal_wrong_dims'), 2)
            self._break(first, fields)
            self._break(second, fields)
        else:
            self._break(kind, fields)
        if r.random() < 0.2:  # a huge max_depth never makes a malformed request acceptable
            fields['max_depth'] = r.choice((UINT32_MAX, UINT32_MAX - 1, 2**31, 10**9))
        return kind, fields

    def _break(self, kind: str, fields: dict) -> None:
        r = self.rng
        lower, upper = fields['goal_lower'], fields['goal_upper']
        n = min(len(lower), len(upper))  # 2 unless another fault changed the goal
        if kind == 'goal_nan':
            for i in r.sample(range(n), r.randrange(1, n + 1)):
                (lower if r.random() < 0.5 else upper)[i] = NAN
        elif kind == 'goal_empty_at_infinity':
            i = r.randrange(n)
            if r.random() < 0.5:  # [inf, inf]: lower <= upper, but nothing is in it
                lower[i] = upper[i] = INF
            else:
                lower[i] = upper[i] = -INF
        elif kind == 'goal_lower_above_upper':
            i = r.randrange(n)
            lower[i], upper[i] = upper[i] + r.choice((1e-9, 0.5, 5.0, 1e300)), lower[i]
        elif kind == 'goal_wrong_dims':
            n = r.choice((1, 3, 4, 7, 64, 1000))
            fields['goal_lower'] = [0.0] * n
            fields['goal_upper'] = [1.0] * n
        elif kind == 'goal_mismatched_dims':
            fields['goal_lower'] = (lower + [1.0] * r.randrange(1, 4) if r.random() < 0.5
                                    else lower[:1])
        elif kind == 'goal_empty':
            fields['goal_lower'], fields['goal_upper'] = [], []
        elif kind == 'goal_one_empty':
            fields['goal_lower' if r.random() < 0.5 else 'goal_upper'] = []
        elif kind == 'start_nan':
            fields['start'][r.randrange(2)] = NAN
        elif kind == 'start_infinite':
            fields['start'][r.randrange(2)] = r.choice((INF, -INF))
        elif kind == 'start_wrong_dims':
            fields['start'] = self.free_point() * r.choice((1, 2, 3, 50)) + [1.0]
        elif kind == 'start_garbage':  # at least one non-finite value, any length >= 1
            n = r.choice((1, 2, 2, 2, 3, 17))
            values = self.garbage_floats(n)
            values[r.randrange(n)] = r.choice((NAN, INF, -INF))
            fields['start'] = values
        elif kind == 'cost_unknown':
            fields['cost'] = self.garbage_string()
            while fields['cost'] in COSTS:
                fields['cost'] = self.garbage_string()
        elif kind == 'cost_unknown_long':
            fields['cost'] = 'steps' + 'x' * r.randrange(10_000, 200_000)
        elif kind == 'goal_garbage_wrong_dims':
            n = r.choice((1, 3, 5, 300))
            fields['goal_lower'] = self.garbage_floats(n)
            fields['goal_upper'] = self.garbage_floats(n)
        else:
            raise AssertionError(kind)

    # -- legal but odd -------------------------------------------------------------------------
    def odd(self) -> tuple[str, dict]:
        r = self.rng
        fields = self.valid()
        if not fields['start']:
            fields['start'] = self.free_point()
        kind = r.choice(('start_far_away', 'goal_far_away', 'goal_unbounded', 'goal_a_point',
                         'depth_one', 'start_in_obstacle'))
        if kind == 'start_far_away':
            fields['start'] = [r.choice((1e300, -1e300, 1e9)), r.uniform(-1e12, 1e12)]
        elif kind == 'goal_far_away':
            fields['goal_lower'] = [1e300, -1e300]
            fields['goal_upper'] = [1.7e308, -1e299]
        elif kind == 'goal_unbounded':
            fields['goal_lower'] = [-INF, r.choice((-INF, 2.0))]
            fields['goal_upper'] = [INF, r.choice((INF, 5.0))]
        elif kind == 'goal_a_point':
            p = self.goal()[0]
            fields['goal_lower'], fields['goal_upper'] = list(p), list(p)
        elif kind == 'depth_one':
            fields['max_depth'] = 1
        else:
            fields['start'] = [3.5, 1.0]
        return kind, fields

    def next(self) -> tuple[str, str, dict]:
        x = self.rng.random()
        if x < 0.2:
            return 'valid', 'ok', self.valid()
        if x < 0.25:
            kind, fields = self.odd()
            return 'odd/' + kind, 'any', fields
        kind, fields = self.malformed()
        return 'bad/' + kind, 'fail', fields


def describe(fields: dict) -> dict:
    """A request in JSON (NaN and infinities as strings, long fields cut short)."""
    def f(v: float) -> float | str:
        return v if math.isfinite(v) else repr(v)
    out = {}
    for key, value in fields.items():
        if isinstance(value, list):
            out[key] = [f(v) for v in value[:6]] + ([f'...{len(value)}'] if len(value) > 6
                                                       else [])
        elif isinstance(value, str):
            out[key] = value[:60] + (f'...({len(value)} chars)' if len(value) > 60 else '')
        else:
            out[key] = value
    return out


def _inside(inner, outer) -> bool:
    """Box ``inner`` lies in box ``outer`` (message boxes, closed)."""
    return (len(inner.lower) == len(outer.lower)
            and all(o <= i for i, o in zip(inner.lower, outer.lower))
            and all(i <= o for i, o in zip(inner.upper, outer.upper)))


def plan_problem(model: dict | None, fields: dict, response) -> str | None:
    """What keeps a successful answer from being a plan on ``model`` into the goal, or None.

    The start lies in the first step's OQB; every later step's OQB contains the region the
    previous step ends in (its next region); the last next region lies in the goal asked for;
    every step names a region of its action in the model whose behaviour is the step's
    expected behaviour and which meets the step's OQB."""
    steps = list(response.steps)
    start = list(response.start)
    goal_lower, goal_upper = list(fields['goal_lower']), list(fields['goal_upper'])
    if not steps:
        inside = all(lo <= v <= hi for v, lo, hi in zip(start, goal_lower, goal_upper))
        return None if inside else f'empty plan but the start {start} is not in the goal'
    first = steps[0].oqb
    if not all(lo <= v <= hi for v, lo, hi in zip(start, first.lower, first.upper)):
        return f'the start {start} is not in the first OQB'
    for k, step in enumerate(steps):
        if k and not _inside(steps[k - 1].next_region, step.oqb):
            return f'step {k}: its OQB does not contain the next region of step {k - 1}'
        if model is not None:
            region = next((r for r in model.get(step.action, ()) if r.id == step.region_id),
                          None)
            if region is None:
                return f'step {k}: {step.action}#{step.region_id} is not in the model'
            if tuple(region.behaviour) != tuple(step.expected_behaviour):
                return (f'step {k}: behaviour {list(step.expected_behaviour)} is not that of '
                        f'{step.action}#{step.region_id} {list(region.behaviour)}')
            if any(max(a, c) > min(b, d) for a, b, c, d in zip(
                    region.box.lower, region.box.upper, step.oqb.lower, step.oqb.upper)):
                return f'step {k}: {step.action}#{step.region_id} does not meet the OQB'
    last = steps[-1].next_region
    if not (all(g <= v for v, g in zip(last.lower, goal_lower))
            and all(v <= g for v, g in zip(last.upper, goal_upper))):
        return 'the last next region is not inside the goal'
    return None


def judge(expect: str, fields: dict, response, model: dict | None = None) -> str | None:
    """What is wrong with an answer, or None (a successful answer's plan is checked)."""
    if expect == 'fail':
        if response.success:
            return 'malformed request answered with success true'
        if len(response.message.strip()) < 10:
            return 'malformed request refused without a clear message'
    elif expect == 'ok':
        if not response.success:
            return 'valid request answered with success false'
        if fields['start'] and list(response.start) != list(fields['start']):
            return f'answer planned from {list(response.start)}, not the start given'
    elif not response.success and not response.message.strip():
        return 'refused without a message'
    if response.success:
        return plan_problem(model, fields, response)
    return None


def fetch_model(node, executor) -> dict | None:
    """The learner's model (/ginko/get_model): the graph is idle, so it is the one planned on."""
    from ginko_learner.conversions import model_from_msg
    from ginko_msgs.srv import GetModel
    client = node.create_client(GetModel, '/ginko/get_model')
    if not client.wait_for_service(timeout_sec=30.0):
        return None
    future = client.call_async(GetModel.Request())
    executor.spin_until_future_complete(future, timeout_sec=30.0)
    result = future.result() if future.done() else None
    return model_from_msg(result.model) if result is not None and result.success else None


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('domain', type=int)
    parser.add_argument('--requests', type=int, default=10_000)
    parser.add_argument('--malformed', type=int, default=0,
                        help='send until this many malformed requests went out (0: --requests)')
    parser.add_argument('--warmup', type=int, default=1_000)
    parser.add_argument('--in-flight', type=int, default=8)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--timeout', type=float, default=30.0)
    parser.add_argument('--goals', type=int, default=0,
                        help='valid goals from a pool of this many (0: every one new)')
    args = parser.parse_args()

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('ginko_fuzz_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(Plan, '/ginko/plan')
    try:
        if not client.wait_for_service(timeout_sec=30.0):
            print(json.dumps({'event': 'error', 'message': '/ginko/plan not available'}))
            return 1
        # Until the planner has the learner's latched model a valid request is refused.
        deadline = time.monotonic() + 60.0
        while True:
            future = client.call_async(Plan.Request(goal_lower=[8.0, 8.0],
                                                    goal_upper=[9.5, 9.5], start=[1.0, 1.0]))
            executor.spin_until_future_complete(future, timeout_sec=10.0)
            if future.done() and future.result().success:
                break
            if time.monotonic() > deadline:
                print(json.dumps({'event': 'error', 'message': 'the planner never planned'}))
                return 1
            time.sleep(0.5)

        model = fetch_model(node, executor)
        if model is None:
            print(json.dumps({'event': 'error', 'message': '/ginko/get_model did not answer'}))
            return 1
        fuzzer = Fuzzer(args.seed, args.goals)
        pending: dict[int, tuple] = {}  # index -> (kind, expect, fields, sent_at, future)
        kinds: dict[str, int] = {}
        lost: list[dict] = []
        wrong: list[dict] = []
        counts = {'sent': 0, 'answered': 0, 'lost': 0, 'wrong': 0, 'plans_checked': 0}
        by_expect = {e: {'sent': 0, 'answered': 0, 'lost': 0, 'wrong': 0}
                     for e in ('fail', 'ok', 'any')}
        latencies: list[float] = []
        started = time.monotonic()
        warmup_done = args.warmup <= 0

        def collect(now: float) -> None:
            for index in list(pending):
                kind, expect, fields, sent_at, future = pending[index]
                if future.done():
                    del pending[index]
                    response = future.result()
                    if response is None:  # the middleware gave up on it
                        counts['lost'] += 1
                        by_expect[expect]['lost'] += 1
                        lost.append({'index': index, 'kind': kind, 'request': describe(fields),
                                     'why': 'future done without a result'})
                        continue
                    counts['answered'] += 1
                    by_expect[expect]['answered'] += 1
                    latencies.append(now - sent_at)
                    problem = judge(expect, fields, response, model)
                    counts['plans_checked'] += bool(response.success)
                    if problem:
                        counts['wrong'] += 1
                        by_expect[expect]['wrong'] += 1
                        if len(wrong) < 40:
                            wrong.append({'index': index, 'kind': kind, 'problem': problem,
                                          'request': describe(fields),
                                          'success': response.success,
                                          'message': response.message[:300]})
                elif now - sent_at > args.timeout:
                    del pending[index]
                    client.remove_pending_request(future)
                    counts['lost'] += 1
                    by_expect[expect]['lost'] += 1
                    lost.append({'index': index, 'kind': kind, 'request': describe(fields),
                                 'why': f'no answer in {args.timeout:.0f} s'})

        def more() -> bool:
            if args.malformed:
                return by_expect['fail']['sent'] < args.malformed
            return counts['sent'] < args.requests

        while more() or pending:
            while more() and len(pending) < args.in_flight:
                if not warmup_done and counts['sent'] >= args.warmup:
                    break
                kind, expect, fields = fuzzer.next()
                kinds[kind] = kinds.get(kind, 0) + 1
                by_expect[expect]['sent'] += 1
                future = client.call_async(Plan.Request(**fields))
                pending[counts['sent']] = (kind, expect, fields, time.monotonic(), future)
                counts['sent'] += 1
            executor.spin_once(timeout_sec=0.05)
            collect(time.monotonic())
            if not warmup_done and counts['sent'] >= args.warmup and not pending:
                warmup_done = True
                print(json.dumps({'event': 'warmup', **counts,
                                  'seconds': round(time.monotonic() - started, 3)}), flush=True)
                sys.stdin.readline()  # the test measures the planner, then lets us go on
        elapsed = time.monotonic() - started
        latencies.sort()
        print(json.dumps({
            'event': 'done', **counts, 'seconds': round(elapsed, 3),
            'rate': round(counts['answered'] / elapsed, 1) if elapsed else None,
            'latency_median': round(latencies[len(latencies) // 2], 4) if latencies else None,
            'latency_max': round(latencies[-1], 4) if latencies else None,
            'kinds': dict(sorted(kinds.items())), 'by_expect': by_expect,
            'lost_requests': lost[:40],
            'wrong_answers': wrong}), flush=True)
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    sys.exit(main())
