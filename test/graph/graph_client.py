"""The client side of the graph test: a separate process talking to `scripts/ginko up` over ROS.

Prints one JSON line per call so the test can assert on every answer.
"""
from __future__ import annotations

import json
import sys
import time

from ginko_commander import GinkoCommander


def emit(**fields) -> None:
    print(json.dumps(fields), flush=True)


def main(domain: int) -> None:
    with GinkoCommander(domain_id=domain, timeout=30.0) as c:
        plan = c.plan([8.0, 8.0], [9.5, 9.5], [1.0, 1.0])
        emit(call='plan_initial', success=plan.success, message=plan.message,
             actions=[s.action for s in plan.steps])
        for name, lower, upper in (('far', [8.0, 8.0], [9.5, 9.5]),
                                   ('home', [0.5, 0.5], [1.5, 1.5]),
                                   ('far_again', [8.0, 8.0], [9.5, 9.5])):
            accepted = c.navigate(lower, upper)
            phases = set()
            while not c.is_task_complete(0.1):
                fb = c.get_feedback()
                if fb is not None:
                    phases.add(fb.phase)
            r = c.get_result()
            emit(call=name, accepted=accepted, success=r.success, message=r.message,
                 steps=r.steps_taken, patch_plans=r.patch_plans, replans=r.replans,
                 final=list(r.final_configuration), phases=sorted(phases), status=c.get_status())
        plan = c.plan([8.0, 8.0], [9.5, 9.5], [1.0, 1.0])
        emit(call='plan_learned', success=plan.success, message=plan.message,
             steps=[{'action': s.action, 'oqb_lower': list(s.oqb.lower),
                     'oqb_upper': list(s.oqb.upper), 'next_lower': list(s.next_region.lower),
                     'next_upper': list(s.next_region.upper)} for s in plan.steps])
        model = c.get_model()
        status = None
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:  # the status published after the last step
            c.spin(0.1)
            status = c.learner_status()
            if status is not None and status.experiences >= model.model.experiences:
                break
        emit(call='model', success=model.success, regions=len(model.model.regions),
             experiences=model.model.experiences,
             status_regions=None if status is None else status.regions,
             status_experiences=None if status is None else status.experiences)


if __name__ == '__main__':
    main(int(sys.argv[1]))
