"""The paper's experiment on a running graph: wander while the learner learns, then navigate.

One driver for everyone who runs it on real graphs (``scripts/ginko run``, the ablation's cells
in ``ginko_lab.ablation``): :func:`run_experiment` starts a ``GinkoSession``, lets the explorer
wander (:func:`wander`: ``explorer_node``, the paper's random wander, in lock-step with the
simulator) until the learner has acknowledged every step, sends navigation tasks through
/ginko/navigate (:func:`navigate`), and says what the model looked like after each phase.
"""
from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

from ginko_commander.commander import GinkoCommander
from ginko_commander.errors import CommanderError
from ginko_commander.session import GinkoSession
from ginko_learner.box import format_box

__all__ = ['GraphRun', 'Wander', 'model_line', 'model_summary', 'navigate',
           'run_experiment', 'wander']

Say = Callable[[str], None]
Box = tuple[Sequence[float], Sequence[float]]


@dataclass(frozen=True)
class Wander:
    """A wander on the graph: steps asked, experiences the learner acknowledged, seconds."""

    steps: int
    learned: int
    seconds: float

    @property
    def steps_per_s(self) -> float:
        return self.steps / max(self.seconds, 1e-9)


def wander(session: GinkoSession, commander: GinkoCommander, steps: int, seed: int, *,
           max_hold: int = 10, grace: float = 30.0,
           progress: Optional[Callable[[int, int], None]] = None,
           say: Optional[Say] = None) -> Wander:
    """Run explorer_node for ``steps`` lock-step steps while the session supervises the graph.

    Returns when the learner has acknowledged every step, or when, the explorer done, it
    acknowledged nothing more for ``grace`` seconds (it lost some: ``learned < steps`` says so).
    ``progress`` gets (experiences learned, steps) when it changes; ``say`` what the session
    did (a node restarted).

    Raises:
        CommanderError: the explorer failed.
    """
    log_path = session.out / 'logs' / 'ginko_explorer.log'
    base_status = commander.learner_status(timeout=5.0)
    base = base_status.experiences if base_status is not None else 0
    robot = session.robot_run
    timeout = [] if robot is None else ['-p', f'timeout:={robot.step_timeout}']  # a robot's step
    with open(log_path, 'a') as log:                                      # takes its time
        proc = subprocess.Popen(
            [sys.executable, '-m', 'ginko_monitor.explorer_node', '--ros-args',
             '-p', f'steps:={steps}', '-p', f'seed:={seed}', '-p', f'max_hold:={max_hold}',
             *timeout, *session.ros_args()],
            env=session.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            preexec_fn=session.preexec_fn('ginko_explorer'))
        start = last_progress = time.monotonic()
        learned = -1
        try:
            while True:
                commander.spin(0.2)
                for line in session.supervise():
                    if say is not None:
                        say(line)
                status = commander.learner_status()
                now = min(status.experiences - base, steps) if status is not None else 0
                if now != learned:
                    learned, last_progress = now, time.monotonic()
                    if progress is not None:
                        progress(learned, steps)
                rc = proc.poll()
                if rc not in (None, 0):
                    raise CommanderError(f'the explorer failed (exit {rc}); see {log_path}')
                if rc == 0 and (learned >= steps or time.monotonic() - last_progress > grace):
                    return Wander(steps, max(learned, 0), time.monotonic() - start)
        finally:
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=10)


def _plan_metrics(commander: GinkoCommander, lower: Sequence[float],
                  upper: Sequence[float], cost: str) -> dict[str, Any]:
    response = commander.plan(lower, upper, (), cost=cost)
    if not response.success:
        return {'planned': False}
    return {'planned': True, 'plan_steps': len(response.steps),
            'expected_steps': float(sum(s.expected_steps for s in response.steps))}


def navigate(commander: GinkoCommander, lower: Sequence[float], upper: Sequence[float], *,
             timeout: float = 900.0, plan_costs: Sequence[str] = ()) -> dict[str, Any]:
    """One navigation task through /ginko/navigate, as a task record (summary.json's keys).

    With ``plan_costs`` (of the planner's costs: ``steps``, ``expected_steps``), first the plan
    each gives from where the robot is (``plan_cost_<cost>``: planned, plan steps, expected
    action steps).
    """
    task: dict[str, Any] = {'goal_lower': list(lower), 'goal_upper': list(upper)}
    for cost in plan_costs:
        task[f'plan_cost_{cost}'] = _plan_metrics(commander, lower, upper, cost)
    start = time.monotonic()
    if not commander.navigate(lower, upper):
        task.update(success=False, message='goal rejected', steps_taken=0, patch_plans=0)
        return task
    result = commander.wait_for_task(timeout=timeout)
    task.update(success=bool(result.success), message=result.message,
                steps_taken=int(result.steps_taken), patch_plans=int(result.patch_plans),
                replans=int(result.replans), explore_steps=int(result.explore_steps),
                seconds=round(time.monotonic() - start, 2))
    return task


def model_summary(model: Any) -> dict[str, Any]:
    """A Model message's counters and regions per action."""
    per_action: dict[str, int] = {}
    for region in model.regions:
        per_action[region.action] = per_action.get(region.action, 0) + 1
    return {'experiences': model.experiences, 'misclassifications': model.misclassifications,
            'repartitions': model.repartitions, 'regions': per_action}


def model_line(when: str, summary: dict[str, Any]) -> str:
    """A model summary in one line."""
    regions = ', '.join(f'{a} {n}' for a, n in summary['regions'].items())
    return (f'model {when}: {summary["experiences"]} experiences, '
            f'{summary["misclassifications"]} misclassifications, {summary["repartitions"]} '
            f'repartitions; regions: {regions}')


def _task_line(task: dict[str, Any]) -> str:
    return (f'  navigate to {format_box(task["goal_lower"], task["goal_upper"])}: '
            f'{"reached" if task["success"] else "FAILED"} in {task["steps_taken"]} steps '
            f'({task["patch_plans"]} patch plans, {task.get("replans", 0)} replans) - '
            f'{task["message"]}')


@dataclass
class GraphRun:
    """What :func:`run_experiment` did, phase by phase (as far as it got)."""

    domain: Optional[int] = None
    wander: Optional[Wander] = None
    after_wander: Optional[dict[str, Any]] = None
    tasks: list[dict[str, Any]] = field(default_factory=list)
    final: Optional[dict[str, Any]] = None
    """The model summary after the tasks (None: no tasks were asked)."""
    error: Optional[str] = None
    """Why it stopped early (a CommanderError's message), else None."""


def run_experiment(session: GinkoSession, *, steps: int, seed: int,
                   tasks: Optional[Sequence[Box]], max_hold: int = 10, grace: float = 30.0,
                   plan_costs: Sequence[str] = (), task_timeout: float = 900.0,
                   settle: float = 0.0, say: Optional[Say] = None,
                   progress: Optional[Callable[[int, int], None]] = None) -> GraphRun:
    """Start the graph, wander ``steps`` steps, navigate ``tasks``, stop the graph.

    ``tasks`` None skips navigation (and the reset before it, never made on a robot:
    ``session.robot_run``); ``settle`` seconds let the
    learner take the last steps of the tasks before the final model is read. A graph call
    that fails ends the run early: ``error`` says why and the phases done so far are kept.

    Raises:
        SessionError: the graph did not start.
    """
    def tell(line: str) -> None:
        if say is not None:
            say(line)

    session.start()
    run = GraphRun(domain=session.domain)
    try:
        tell(f'GINKO is up on ROS_DOMAIN_ID={session.domain}')
        cpus = session.cpus_line()
        if cpus:
            tell('  ' + cpus)
        with GinkoCommander(domain_id=session.domain,
                            namespace=session.namespace) as commander:
            if steps:
                tell(f'wandering {steps} steps (seed {seed}) while learning ...')
                run.wander = wander(session, commander, steps, seed, max_hold=max_hold,
                                    grace=grace, progress=progress, say=say)
            run.after_wander = model_summary(commander.get_model().model)
            tell(model_line('after the wander', run.after_wander))
            if tasks is not None:
                if session.robot_run is None:  # a robot is never reset: it starts where it is
                    commander.reset()
                for lower, upper in tasks:
                    run.tasks.append(navigate(commander, lower, upper, timeout=task_timeout,
                                              plan_costs=plan_costs))
                    tell(_task_line(run.tasks[-1]))
                if settle:
                    commander.spin(settle)  # the learner takes the last steps from its topics
                run.final = model_summary(commander.get_model().model)
                tell(model_line('after the tasks', run.final))
    except CommanderError as err:
        run.error = str(err)
    finally:
        session.stop()
    return run
