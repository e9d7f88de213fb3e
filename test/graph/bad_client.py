"""Sends bad requests to every service and the action of a running graph; prints JSON lines."""
from __future__ import annotations

import json
import math
import sys

from ginko_msgs.srv import Assist, Classify, GetModel, Plan, Relearn, Reset
from ginko_msgs.srv import ExecuteAction

from ginko_commander import GinkoCommander

NAN, INF = math.nan, math.inf
PLAN = [
    ('goal_wrong_dims', dict(goal_lower=[8.0], goal_upper=[9.5])),
    ('goal_empty', dict(goal_lower=[], goal_upper=[])),
    ('goal_nan', dict(goal_lower=[NAN, 8.0], goal_upper=[9.5, 9.5])),
    ('goal_lower_above_upper', dict(goal_lower=[9.0, 8.0], goal_upper=[8.0, 9.5])),
    ('goal_empty_at_infinity', dict(goal_lower=[INF, 8.0], goal_upper=[INF, 9.5])),
    ('start_nan', dict(goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5], start=[NAN, 1.0])),
    ('start_infinite', dict(goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5], start=[INF, 1.0])),
    ('start_wrong_dims', dict(goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5], start=[1.0])),
    ('cost_unknown', dict(goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5], cost='cheapest')),
]


def main(domain: int) -> None:
    out = []
    with GinkoCommander(domain_id=domain, timeout=20.0) as c:
        for name, fields in PLAN:
            r = c._call('plan', Plan.Request(**fields))
            out.append(('plan/' + name, r.success, r.message))
        for name, req in (
                ('unknown_action', Classify.Request(action='fly', configuration=[1.0, 1.0])),
                ('wrong_dims', Classify.Request(action='move_right', configuration=[1.0])),
                ('nan', Classify.Request(action='move_right', configuration=[NAN, 1.0])),
                ('empty_action', Classify.Request(action='', configuration=[1.0, 1.0]))):
            r = c._call('classify', req)
            out.append(('classify/' + name, r.success, r.message))
        r = c._call('get_model', GetModel.Request(action='fly'))
        out.append(('get_model/unknown_action', r.success, r.message))
        for name, req in (('bad_repartitioning', Relearn.Request(repartitioning='partial')),
                          ('bad_boundary', Relearn.Request(boundary='wide')),
                          ('bad_consistency', Relearn.Request(consistency='lazy')),
                          ('unknown_action', Relearn.Request(action='fly'))):
            r = c._call('relearn', req)
            out.append(('relearn/' + name, r.success, r.message))
        for name, req in (('nan', Reset.Request(configuration=[NAN, 1.0])),
                          ('inside_obstacle', Reset.Request(configuration=[3.5, 1.0])),
                          ('outside_room', Reset.Request(configuration=[20.0, 1.0])),
                          ('wrong_dims', Reset.Request(configuration=[1.0, 1.0, 1.0]))):
            r = c._call('reset', req)
            out.append(('reset/' + name, r.success, r.message))
        r = c._call('execute', ExecuteAction.Request(action='fly'))
        out.append(('execute/unknown_action', r.success, r.message))
        client = c.node.create_client(Assist, '/ginko/assist')
        client.wait_for_service(timeout_sec=20.0)
        r = c._wait(client.call_async(Assist.Request(actions=['move_up'])))
        out.append(('assist/no_request_open', r.success, r.message))
        for name, lower, upper in (('wrong_dims', [8.0], [9.5]),
                                   ('lower_above_upper', [9.0, 9.0], [8.0, 8.0]),
                                   ('nan', [NAN, 8.0], [9.5, 9.5]),
                                   ('empty', [], [])):
            accepted = c.navigate(lower, upper)
            result = c.wait_for_task(60.0) if accepted else None
            out.append(('navigate/' + name, bool(result and result.success),
                        result.message if result else 'rejected'))
        # Still answering after all that.
        r = c.plan([8.0, 8.0], [9.5, 9.5], [1.0, 1.0])
        out.append(('plan/still_answers', r.success, r.message))
    for name, success, message in out:
        print(json.dumps({'case': name, 'success': success, 'message': message}), flush=True)


if __name__ == '__main__':
    main(int(sys.argv[1]))
