"""A run on a robot: GINKO's graph with ginko_adapter and a robot file instead of the simulator.

``GinkoSession(robot=FILE)`` starts the learner, planner, monitor and recorder plus the adapter
(``ginko_adapter.adapter_node``), and no simulator, unless the simulator is asked for as the
robot (``ginko_sim.standard_interfaces`` true in the overrides: then it runs with its standard
interfaces beside the adapter, which is how the simulator is driven through a robot file). The
run folder keeps what the run was made with:

- ``robot.yaml``: the robot file, copied (the adapter reads this copy);
- ``initial_model.yaml``: the learner's initial model built from it
  (``Robot.initial_model``: each action's ``behaviour`` its one region, all-zero where unknown);
- ``memory/experiences.jsonl``: with ``resume=RUN``, the journal of the earlier run RUN to
  start from, copied (RUN is left as it was), so learning accumulates across runs; RUN must have
  been made with the same robot (``ginko_adapter.robot_file.difference``), and the adapter's
  episodes continue after RUN's last one, so that (episode, step) stays unique.

The robot is never reset: a robot run starts wherever the robot stands. Ours, not the paper's.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Optional

if TYPE_CHECKING:  # the adapter's robot file is read by the session, not imported here
    from ginko_adapter.robot_file import Robot

ROBOT_FILE = 'robot.yaml'
INITIAL_MODEL_FILE = 'initial_model.yaml'
JOURNAL = Path('memory') / 'experiences.jsonl'
#: Seconds a lock-step client waits for a step beyond the robot's longest action and settle
#: time (twice that, and the time the adapter waits for readings).
STEP_MARGIN = 5.0


class RobotRunError(Exception):
    """The robot file, or the run to resume, cannot be used; one line saying why."""


@dataclass
class RobotRun:
    """What a session on a robot needs: the robot, its files in the run folder, overrides."""

    robot: Robot
    source: Path
    robot_file: Path
    initial_model: Path
    resumed_from: Optional[Path] = None
    first_episode: int = 0
    overrides: dict = field(default_factory=dict)

    @property
    def step_timeout(self) -> float:
        """Seconds a lock-step client should wait for one step of this robot."""
        return 2.0 * self.robot.longest_step + self.robot.stale_after + STEP_MARGIN

    def session_info(self) -> dict:
        """The robot's entry of session.json."""
        return {'name': self.robot.name, 'file': str(self.robot_file),
                'source': str(self.source), 'signature': self.robot.signature_digest(),
                'resumed_from': str(self.resumed_from) if self.resumed_from else None}


def load(path: Path | str):
    """The validated robot file; RobotRunError of one line (the robot file's error)."""
    from ginko_adapter.errors import RobotFileError
    from ginko_adapter.robot_file import load_robot
    try:
        return load_robot(path)
    except RobotFileError as err:
        raise RobotRunError(str(err)) from None


def prepare(out: Path, source: Path | str, *, resume: Optional[Path | str] = None) -> RobotRun:
    """Check the robot file (and the run to resume), write its files into ``out``."""
    import yaml

    from ginko_adapter.robot_file import difference
    source = Path(source)
    robot = load(source)
    out.mkdir(parents=True, exist_ok=True)
    first_episode = 0
    resumed = None
    if resume is not None:
        resumed = Path(resume).resolve()
        first_episode = _check_resume(resumed, out, robot, difference)
    robot_file = out / ROBOT_FILE
    if source.resolve() != robot_file.resolve():
        robot_file.write_text(robot.text, encoding='utf-8')
    initial = out / INITIAL_MODEL_FILE
    initial.write_text(
        f'# The initial model of robot {robot.name!r}, built from its robot file by '
        f'ginko_commander.robot_run\n# (an action without a behaviour is unknown: all zero).\n'
        + yaml.safe_dump(robot.initial_model(), sort_keys=False), encoding='utf-8')
    if resumed is not None:
        (out / JOURNAL).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(resumed / JOURNAL, out / JOURNAL)
    run = RobotRun(robot=robot, source=source.resolve(), robot_file=robot_file,
                   initial_model=initial, resumed_from=resumed, first_episode=first_episode)
    run.overrides = {
        'ginko_adapter': {'robot': str(robot_file), 'first_episode': first_episode},
        'ginko_learner': {'initial_model': str(initial)},
        'ginko_planner': {'step_timeout': run.step_timeout},
    }
    return run


def _check_resume(resumed: Path, out: Path, robot, difference) -> int:
    """The first episode after the run ``resumed``; RobotRunError when it cannot be resumed."""
    from ginko_learner.errors import ModelFileError
    from ginko_learner.journal import read_journal
    if resumed == out.resolve():
        raise RobotRunError(f'--resume {resumed}: give a new --out for the resumed run; the run '
                            f'resumed from stays as it was')
    if not (resumed / JOURNAL).is_file():
        raise RobotRunError(f'--resume {resumed}: no learner journal there ({JOURNAL})')
    if not (resumed / ROBOT_FILE).is_file():
        raise RobotRunError(f'--resume {resumed}: that run was not made with a robot file (no '
                            f'{ROBOT_FILE})')
    before = load(resumed / ROBOT_FILE)
    what = difference(before, robot)
    if what:
        raise RobotRunError(f'--resume {resumed}: that run was made with another robot file '
                            f'({what}); resume it with the same robot')
    last = -1
    try:
        for entry in read_journal(resumed / JOURNAL):
            if not isinstance(entry, dict):
                last = max(last, entry.episode)
    except ModelFileError as err:
        raise RobotRunError(f'--resume {resumed}: {err}') from None
    return last + 1
