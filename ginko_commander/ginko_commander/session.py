"""GinkoSession: GINKO's node graph as separate processes on a private ROS domain.

The Python orchestration the users asked for (launch is not on PyPI): it starts every node as
its own process with one params file, waits until every service answers, restarts a node that
dies or hangs (the learner restores its journal; ``liveness``), and stops everything cleanly,
recorder last.

>>> with GinkoSession(out='runs/demo') as session:   # doctest: +SKIP
...     print(session.domain)
"""
from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Optional, Sequence

from ginko_commander.errors import SessionError
from ginko_commander.liveness import ParameterProbe, Watchdog, process_state

SERVICES = ('/ginko/sim/get_world', '/ginko/sim/reset', '/ginko/classify', '/ginko/get_model',
            '/ginko/relearn', '/ginko/plan')
ACTIONS = ('/ginko/navigate',)
RECORDER_READY = 'the recorder (subscribed to the streams)'
DOMAIN_LOCK_DIR = Path('/tmp/ginko-domains')
MAX_DOMAIN = 232  # Fast DDS cannot open the ports of higher domains
MAX_RESTARTS, RESTART_WINDOW = 10, 60.0  # restarts of one node per window (s): a rate budget
SIM_RESET_WITHIN = 60.0  # s a restarted simulator has to answer before the session stops waiting
RESTART_EPISODES = 1_000_000  # a simulator restarted k times numbers its episodes from k * this
CPU_AFFINITY = ('off', 'lockstep', 'auto')
# The lock-step pair: the simulator and the process that drives it one round trip a step.
LOCKSTEP_NODES = frozenset({'ginko_sim', 'ginko_explorer', 'ginko_adapter'})
# Left on every core: the planner follows no stream during a wander and answers bursts of
# requests (/ginko/plan, navigation), which on the followers' core alone lost first answers to
# 50 clients at once (test_load: a response the server could not match to its client in time).
UNPLACED_NODES = frozenset({'ginko_planner'})
AUTO_MOST_CPUS = 3  # 'auto' places the pair on machines with at most this many cores


def lockstep_cpus(mode: str, allowed: set[int] | frozenset[int]
                  ) -> Optional[tuple[frozenset[int], frozenset[int]]]:
    """(cores of the lock-step pair, cores of the followers), or None: leave it to the OS.

    A lock-step step is serial: the explorer waits for the simulator and the simulator for the
    explorer, so the pair never needs two cores at once, and sharing one costs it nothing. The
    followers of the streams (learner, recorder, monitor) wake on every message the
    pair publishes; where they share the pair's cores they delay its wake-ups, which is what
    most of a step's time is on a machine with few cores (``bench/graph_rate.py``: on 2 cores
    the wander went from ~1,850 to ~2,150 steps/s with the pair on one core and the followers
    on the other). ``mode``: 'off' (the OS decides), 'lockstep' (the pair on the lowest allowed
    core, the followers on the rest; needs two allowed cores) or 'auto' ('lockstep' on machines
    with 2 to ``AUTO_MOST_CPUS`` allowed cores: with more, the followers have cores of their
    own). ``allowed``: the cores this process may use (``os.sched_getaffinity(0)``). The
    planner (``UNPLACED_NODES``) is left on all of them.
    """
    if mode not in CPU_AFFINITY:
        raise SessionError(f'cpu_affinity must be one of {", ".join(CPU_AFFINITY)}, '
                           f'got {mode!r}')
    cores = sorted(allowed)
    if mode == 'off' or len(cores) < 2 or (mode == 'auto' and len(cores) > AUTO_MOST_CPUS):
        return None
    return frozenset(cores[:1]), frozenset(cores[1:])


def default_params_file() -> Path:
    """The params file shipped with ginko_commander."""
    here = Path(__file__).resolve().parents[1] / 'params' / 'default.yaml'
    try:
        from ament_index_python.packages import get_package_share_directory
        shared = Path(get_package_share_directory('ginko_commander')) / 'params' / 'default.yaml'
        if shared.is_file():
            return shared
    except (ImportError, LookupError, ValueError):
        pass
    return here


@dataclass
class NodeProcess:
    """One node of the graph, its command line and its running process."""

    name: str
    module: str
    parameters: dict = field(default_factory=dict)
    process: Optional[subprocess.Popen] = None
    restarts: int = 0
    hung: int = 0  # times it stopped answering and was killed to be restarted
    log: Optional[IO[str]] = None
    started_at: float = 0.0
    restarted_at: list[float] = field(default_factory=list)
    """When it was restarted within the last ``restart_window`` s (the budget)."""

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None


def check_namespace(namespace: Optional[str]) -> str:
    """``namespace`` as ROS writes it (``robot1`` -> ``/robot1``; None or '' -> ''), or
    SessionError: every token a letter or ``_`` then letters, digits or ``_`` (ROS 2 names)."""
    import re
    if not namespace or namespace.strip('/') == '':
        return ''
    name = '/' + namespace.strip('/')
    if not re.fullmatch(r'(/[A-Za-z_][A-Za-z0-9_]*)+', name) or '__' in name:
        raise SessionError(f'namespace {namespace!r} is not a ROS 2 namespace: tokens of '
                           f'letters, digits and _ separated by /, none starting with a digit')
    return name


def lock_path(domain: int, namespace: str = '') -> Path:
    """The lock file of one graph: per domain and namespace (``/robot1`` -> ``42@robot1``)."""
    name = namespace.strip('/').replace('/', '.')
    return DOMAIN_LOCK_DIR / (f'{domain}@{name}.lock' if name else f'{domain}.lock')


def _held(path: Path) -> bool:
    """Whether a session holds the lock ``path`` (a shared try-lock fails on an exclusive one)."""
    try:
        with open(path, 'a+') as probe:
            try:
                fcntl.flock(probe, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except OSError:
                return True
            fcntl.flock(probe, fcntl.LOCK_UN)
    except OSError:
        return False
    return False


def _holder(path: Path) -> str:
    """What the lock's holder wrote into it (its run folder and pid), for the refusal."""
    try:
        text = ' '.join(path.read_text().split())
    except OSError:
        return ''
    return f' ({text})' if text else ''


def acquire_domain(preferred: Optional[int] = None, *, namespace: str = '',
                   holder: str = '', source: str = '--domain') -> tuple[int, IO[str]]:
    """A ROS domain id and its lock, held until the lock is closed.

    ``preferred`` is taken as is, or refused (SessionError) when another GINKO graph on this
    machine holds it in the same ``namespace`` (graphs in different namespaces share a domain
    without crosstalk); ``source`` names where it came from for that message (``--domain``,
    ``ROS_DOMAIN_ID``). Without it, the first domain from 42 up that no GINKO graph holds in
    any namespace: a private domain. ``holder`` (a run folder) is written into the lock so
    that a refusal can say who holds it.
    """
    namespace = check_namespace(namespace)
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = [preferred] if preferred is not None else [
        *range(42, MAX_DOMAIN + 1), *range(1, 42)]
    for domain in candidates:
        if domain is None or not 0 <= domain <= MAX_DOMAIN:
            raise SessionError(f'ROS_DOMAIN_ID must be 0..{MAX_DOMAIN}, got {domain}')
        if preferred is None and any(_held(p) for p in [
                lock_path(domain), *DOMAIN_LOCK_DIR.glob(f'{domain}@*.lock')]):
            continue  # a graph uses it, in some namespace: not private
        path = lock_path(domain, namespace)
        lock = open(path, 'a+')  # not 'w': a refused opener must not erase the holder's line
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            if preferred is not None:
                where = f' in namespace {namespace}' if namespace else ''
                other = ('choose another with --domain' if source == '--domain' else
                         f'pass --domain N, another --namespace, or unset {source}')
                raise SessionError(f'domain {domain} ({source}) is held by another GINKO graph '
                                   f'on this machine{where}{_holder(path)}; {other}') from None
            continue
        lock.truncate(0)
        lock.write(f'{holder} pid {os.getpid()}\n' if holder else f'pid {os.getpid()}\n')
        lock.flush()
        return domain, lock
    raise SessionError('every ROS domain 0..232 is held by a GINKO session on this machine')


class GinkoSession:
    """Starts, supervises and stops the GINKO node graph.

    Args:
        out: the run folder: logs, the learner's journal, the bag, session.json.
        domain: ROS_DOMAIN_ID; None picks a free one (42 first).
        domain_source: where ``domain`` came from, for the refusal when another graph holds
            it (``--domain``, or ``ROS_DOMAIN_ID`` when it is the user's environment's).
        world: a world name or path for the simulator.
        params: the params YAML for every node (ROS 2 params-file format).
        record: start the recorder (needs ginko_bag).
        localhost_only: discover nothing beyond this machine.
        overrides: per node name, parameters that win over the params file.
        python: interpreter for the node processes.
        restart: restart a node that dies.
        max_restarts: restarts of one node allowed within any ``restart_window`` seconds: a
            rate, not a lifetime cap, so a long run cannot use it up by bad luck while a node
            that dies on every start is given up on within a minute.
        restart_window: the budget's window in seconds.
        cpu_affinity: where the node processes run (``lockstep_cpus``): 'off' (the default:
            the OS decides; also for several graphs on one machine at once), 'lockstep' or
            'auto'. Processes started beside the session take theirs from ``preexec_fn``.
        robot: a robot file: GINKO on that robot through ginko_adapter, no simulator (unless
            ``ginko_sim.standard_interfaces`` is overridden true: the simulator as the robot);
            see ``ginko_commander.robot_run``. The robot is never reset.
        resume: with ``robot``, an earlier robot run folder whose journal the learner starts
            from (copied; same robot file).
        namespace: every node, topic, service and action under ``/NAME/`` (``-r __ns:=``);
            graphs in different namespaces share a domain without crosstalk. '': none.
        foxglove: a TCP port: serve the graph's topics over the Foxglove WebSocket protocol
            there (``ginko_bag.foxglove_node``; 0: any free port), on localhost only unless
            ``localhost_only`` is false. None: no live view.
    """

    def __init__(self, *, out: Path | str, domain: Optional[int] = None,
                 domain_source: str = '--domain',
                 world: Optional[str] = None, params: Optional[Path | str] = None,
                 record: bool = True, localhost_only: bool = True,
                 overrides: Optional[dict[str, dict]] = None,
                 python: str = sys.executable, restart: bool = True,
                 max_restarts: int = MAX_RESTARTS, restart_window: float = RESTART_WINDOW,
                 cpu_affinity: str = 'off',
                 robot: Optional[Path | str] = None,
                 resume: Optional[Path | str] = None, namespace: str = '',
                 foxglove: Optional[int] = None) -> None:
        self.namespace = check_namespace(namespace)
        self.out = Path(out).resolve()
        self.params = Path(params).resolve() if params else default_params_file()
        if not self.params.is_file():
            raise SessionError(f'params file {self.params} does not exist')
        self._check_params(self.params)
        self.cpu_affinity = cpu_affinity
        self.cpus = lockstep_cpus(cpu_affinity, os.sched_getaffinity(0))
        self.requested_domain = domain
        self.domain_source = domain_source
        self.domain: Optional[int] = None
        self._domain_lock: Optional[IO[str]] = None
        self.localhost_only = localhost_only
        self.python = python
        self.restart = restart
        self.max_restarts = max_restarts
        self.watchdog = Watchdog()
        self._liveliness: Optional[ParameterProbe] = None  # made once the graph is up
        self.restart_window = restart_window
        self._sim_reset: Optional[tuple[float, _Probe]] = None  # (deadline, probe)
        overrides = {k: dict(v) for k, v in (overrides or {}).items()}
        if world:
            overrides.setdefault('ginko_sim', {})['world'] = world
            self._world_initial_model(world, overrides)
        overrides.setdefault('ginko_learner', {})['run_dir'] = str(self.out)
        self.robot_run = self._robot_run(robot, resume, overrides)
        sim_as_robot = overrides.get('ginko_sim', {}).get('standard_interfaces') is True
        self.nodes: list[NodeProcess] = [
            *([NodeProcess('ginko_sim', 'ginko_sim.sim_node')]
              if self.robot_run is None or sim_as_robot else []),
            *([NodeProcess('ginko_adapter', 'ginko_adapter.adapter_node')]
              if self.robot_run is not None else []),
            NodeProcess('ginko_learner', 'ginko_learner.learner_node'),
            NodeProcess('ginko_planner', 'ginko_planner.planner_node'),
            NodeProcess('ginko_monitor', 'ginko_monitor.monitor_node'),
        ]
        self.record = record and _importable('ginko_bag.recorder_node')
        if self.record:
            overrides.setdefault('ginko_recorder', {})['output'] = str(self.out / 'bag')
            self.nodes.append(NodeProcess('ginko_recorder', 'ginko_bag.recorder_node'))
        self.foxglove = foxglove
        if foxglove is not None:
            if not 0 <= foxglove <= 65535:
                raise SessionError(f'the Foxglove port must be 0..65535, got {foxglove}')
            overrides.setdefault('ginko_foxglove', {}).update(
                port=foxglove, host='127.0.0.1' if localhost_only else '0.0.0.0')
            self.nodes.append(NodeProcess('ginko_foxglove', 'ginko_bag.foxglove_node'))
        for node in self.nodes:
            node.parameters = overrides.get(node.name, {})
        self.events: list[str] = []

    def _robot_run(self, robot, resume, overrides: dict):
        """The robot run's files and overrides (merged under ``overrides``), or None."""
        if robot is None:
            if resume is not None:
                raise SessionError('--resume needs --robot: it resumes a run on a robot')
            if overrides.get('ginko_sim', {}).get('standard_interfaces') is True:
                raise SessionError('ginko_sim.standard_interfaces=true makes the simulator a '
                                   'plain ROS robot that GINKO reaches through a robot file: '
                                   'give --robot FILE too (ginko_adapter/robots/ has one per '
                                   'world)')
            return None
        from ginko_commander import robot_run
        try:
            run = robot_run.prepare(self.out, robot, resume=resume)
        except robot_run.RobotRunError as err:
            raise SessionError(str(err)) from None
        for node, values in run.overrides.items():
            overrides[node] = {**values, **overrides.get(node, {})}
        return run

    def _world_initial_model(self, world: str, overrides: dict) -> None:
        """A shipped world's own initial model for the learner (``ranges``: six sensors),
        unless the overrides or the params file name one."""
        import yaml

        from ginko_learner.initial_model import (default_initial_model_path,
                                                 initial_model_path_for_world)
        own = initial_model_path_for_world(world)
        learner = overrides.setdefault('ginko_learner', {})
        section = (yaml.safe_load(self.params.read_text()) or {}).get('ginko_learner') or {}
        if own == default_initial_model_path() or 'initial_model' in learner or \
                (section.get('ros__parameters') or {}).get('initial_model'):
            return
        learner['initial_model'] = str(own)

    @staticmethod
    def _check_params(path: Path) -> None:
        import yaml
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as err:  # one line: the CLI prints it as its error
            raise SessionError(f'params file {path} is not valid YAML: '
                               f'{" ".join(str(err).split())}') from err
        if not isinstance(data, dict) or not all(
                isinstance(v, dict) and isinstance(v.get('ros__parameters', {}), dict)
                for v in data.values()):
            raise SessionError(f'params file {path} must map node names to '
                               f'{{ros__parameters: {{...}}}} sections')

    # --- environment ------------------------------------------------------------------------
    @property
    def env(self) -> dict[str, str]:
        """The environment of every node: this session's domain, localhost-only discovery."""
        env = dict(os.environ)
        env['ROS_DOMAIN_ID'] = str(self.domain)
        if self.localhost_only:
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['PYTHONUNBUFFERED'] = '1'
        env['RCUTILS_COLORIZED_OUTPUT'] = '0'
        return env

    def name(self, name: str) -> str:
        """A GINKO name (``/ginko/plan``) as this graph has it (``/NAME/ginko/plan``)."""
        return f'{self.namespace}/{name.lstrip("/")}'

    def ros_args(self) -> list[str]:
        """``--ros-args`` remaps of every process of the graph (its namespace)."""
        return ['-r', f'__ns:={self.namespace}'] if self.namespace else []

    def _command(self, node: NodeProcess) -> list[str]:
        cmd = [self.python, '-m', node.module, '--ros-args', '-r', f'__node:={node.name}',
               *self.ros_args(), '--params-file', str(self.params)]
        for key, value in node.parameters.items():
            cmd += ['-p', f'{key}:={_param_literal(value)}']
        return cmd

    def cpus_for(self, name: str) -> Optional[frozenset[int]]:
        """The cores a process of node ``name`` runs on; None: wherever the OS puts it."""
        if self.cpus is None or name in UNPLACED_NODES:
            return None
        return self.cpus[0] if name in LOCKSTEP_NODES else self.cpus[1]

    def cpus_line(self) -> Optional[str]:
        """Where the processes run, in one line for the user; None when the OS decides."""
        if self.cpus is None:
            return None
        pair, others = (','.join(map(str, sorted(c))) for c in self.cpus)
        return (f'cores: the simulator and the explorer on {pair}, the learner, monitor and '
                f'recorder on {others}, the planner on any (--cpu-affinity '
                f'{self.cpu_affinity}; off lets the OS decide)')

    def preexec_fn(self, name: str):
        """For ``subprocess.Popen(preexec_fn=...)`` of a process started beside the session
        (``ginko_explorer``): puts it on its cores (``cpus_for``) and ends it with the
        session's process, as the session's own nodes."""
        cpus = self.cpus_for(name)

        def prepare() -> None:
            if cpus is not None:
                try:  # inherited by every thread the process starts
                    os.sched_setaffinity(0, cpus)
                except OSError:
                    pass  # a placement the system refuses: the OS decides, as with 'off'
            _die_with_parent()
        return prepare

    # --- life cycle -------------------------------------------------------------------------
    def start(self, timeout: float = 60.0) -> None:
        """Start every node and wait until every service and action answers."""
        self.domain, self._domain_lock = acquire_domain(
            self.requested_domain, namespace=self.namespace, holder=f'run folder {self.out}',
            source=self.domain_source)
        (self.out / 'logs').mkdir(parents=True, exist_ok=True)
        for node in self.nodes:
            self._launch(node)
        self._write_session_file()
        try:
            self.wait_ready(timeout)
        except BaseException:  # never leave node processes behind
            self.stop()
            raise

    def _launch(self, node: NodeProcess) -> None:
        if node.log is None:
            node.log = open(self.out / 'logs' / f'{node.name}.log', 'a', buffering=1)
        node.log.write(f'--- {time.strftime("%Y-%m-%d %H:%M:%S")} starting '
                       f'{" ".join(self._command(node))}\n')
        node.process = subprocess.Popen(self._command(node), env=self.env, stdout=node.log,
                                        stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                        start_new_session=True,
                                        preexec_fn=self.preexec_fn(node.name))
        node.started_at = time.monotonic()
        if self._liveliness is not None:
            self._liveliness.start(node.name)

    def wait_ready(self, timeout: float) -> float:
        """Block until every service and the navigation action answer; return seconds taken."""
        start = time.monotonic()
        assert self.domain is not None  # started
        probe = _Probe(self.domain, self.namespace)
        try:
            pending = list(SERVICES) + list(ACTIONS) + ([RECORDER_READY] if self.record else [])
            while pending:
                for node in self.nodes:
                    if not node.alive() and node.process is not None:
                        rc = node.process.returncode
                        raise SessionError(
                            f'{node.name} exited with code {rc} while starting; see '
                            f'{self.out / "logs" / (node.name + ".log")}:\n'
                            + _tail(self.out / 'logs' / f'{node.name}.log'))
                pending = [name for name in pending
                           if name == RECORDER_READY or not probe.ready(name)]
                if pending == [RECORDER_READY] and probe.recorder_follows_streams():
                    pending = []
                if pending and time.monotonic() - start > timeout:
                    names = [self.name(n) if n.startswith('/') else n for n in pending]
                    raise SessionError(f'not ready after {timeout:.0f} s: '
                                       f'{", ".join(names)} do not answer')
            if self.robot_run is not None:  # never reset: wait until every sensor has read
                probe.wait_for_world(max(timeout - (time.monotonic() - start), 1.0))
            else:
                # A new episode now that everybody listens: the simulator's first configuration
                # was published before the learner and the recorder subscribed.
                probe.reset()
        finally:
            probe.close()
        return time.monotonic() - start

    def _kill_hung(self) -> list[str]:
        """SIGKILL every node that stopped answering (``ginko_commander.liveness``), so that
        it is restarted as a dead one is."""
        done = []
        now = time.monotonic()
        if self._liveliness is None and self.domain is not None:
            self._liveliness = ParameterProbe(self.domain)
        for node in self.nodes:
            process = node.process
            if process is None or not node.alive():
                continue
            silent = self._liveliness.silent_for(node.name, now) if self._liveliness else 0.0
            why = self.watchdog.verdict(node.name, process_state(process.pid), now=now,
                                        silent_for=silent)
            if not why:
                continue
            if not self.restart or self._over_budget(node):
                line = f'{node.name} stopped answering; not restarted'
                if line not in self.events:
                    done.append(f'{line}: {why}')
                    self.events.append(line)
                continue
            node.hung += 1
            process.kill()  # a stopped process dies of SIGKILL too
            process.wait()
            self.watchdog.forget(node.name)
            line = f'{node.name} (pid {process.pid}) stopped answering: {why}; killed'
            done.append(line)
            self.events.append(line)
        if done:
            self._write_session_file()  # noticed now; the restart follows in supervise
        return done

    def supervise(self) -> list[str]:
        """Restart every node that died or hung; return what was done (one line each)."""
        done = self._kill_hung()
        for node in self.nodes:
            if node.process is None or node.alive():
                continue
            rc = node.process.returncode
            if not self.restart or self._over_budget(node):
                line = (f'{node.name} exited with code {rc}; not restarted'
                        + (f' ({self.max_restarts} restarts in {self.restart_window:.0f} s)'
                           if self.restart else ''))
                if line not in self.events:
                    done.append(line)
                    self.events.append(line)
                continue
            node.restarts += 1
            node.restarted_at.append(time.monotonic())
            if node.name == 'ginko_recorder':
                node.parameters['append'] = True  # continue the bag in a new split file
            if node.name == 'ginko_sim' and self.robot_run is None:  # back at its start
                node.parameters['first_episode'] = RESTART_EPISODES * node.restarts
            if node.name == 'ginko_adapter':  # a new episode where the robot stands
                node.parameters['first_episode'] = (self.robot_run.first_episode
                                                    + RESTART_EPISODES * node.restarts)
            self._launch(node)
            if node.name == 'ginko_sim' and self.robot_run is None and self._sim_reset is None:
                assert self.domain is not None  # started
                self._sim_reset = (time.monotonic() + SIM_RESET_WITHIN,
                                   _Probe(self.domain, self.namespace))
            line = (f'{node.name} exited with code {rc}; restarted (restart {node.restarts}, '
                    f'{len(node.restarted_at)} of {self.max_restarts} allowed in '
                    f'{self.restart_window:.0f} s)')
            done.append(line)
            self.events.append(line)
        done += self._reset_when_ready()
        if done:
            self._write_session_file()
        return done

    def _over_budget(self, node: NodeProcess) -> bool:
        """Whether ``node`` used its restarts of the last ``restart_window`` seconds."""
        since = time.monotonic() - self.restart_window
        node.restarted_at[:] = [t for t in node.restarted_at if t > since]
        return len(node.restarted_at) >= self.max_restarts

    def _reset_when_ready(self) -> list[str]:
        """Reset a restarted simulator once it answers: its start configuration went out
        before the learner and the recorder matched it, and without it the first step would
        not be an experience. Checked on every ``supervise`` without blocking it, so that
        nodes killed meanwhile (the simulator again, say) are restarted at once."""
        if self._sim_reset is None:
            return []
        deadline, probe = self._sim_reset
        sim = self.node('ginko_sim')
        if sim.alive() and not (probe.ready('/ginko/sim/get_world')
                                and probe.ready('/ginko/sim/reset')):
            if time.monotonic() < deadline:
                return []
            line = (f'ginko_sim did not answer {SIM_RESET_WITHIN:.0f} s after its restart; '
                    f'not reset')
        elif not sim.alive():
            return []  # died again: restarted by the caller, and reset once it answers
        else:
            time.sleep(0.5)  # let the subscribers' readers match the new writers
            try:
                probe.reset()
                line = ''
            except Exception as err:  # noqa: BLE001 - killed again mid-call: next restart
                line = f'ginko_sim restarted but its reset failed ({err})'
        self._sim_reset = None
        probe.close()
        return [line] if line else []

    def stop(self, timeout: float = 10.0) -> None:
        """SIGTERM every node, the recorder last so it records the others' last words."""
        order = [n for n in self.nodes if n.name != 'ginko_recorder'] + [
            n for n in self.nodes if n.name == 'ginko_recorder']
        for group in (order[:-1], order[-1:]) if self.record else (order, []):
            for node in group:
                if node.alive():
                    assert node.process is not None  # alive
                    node.process.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + timeout
            for node in group:
                if node.process is None:
                    continue
                try:
                    node.process.wait(timeout=max(deadline - time.monotonic(), 0.1))
                except subprocess.TimeoutExpired:
                    node.process.kill()
                    node.process.wait()
        if self._liveliness is not None:
            self._liveliness.close()
            self._liveliness = None
        if self._sim_reset is not None:
            self._sim_reset[1].close()
            self._sim_reset = None
        for node in self.nodes:
            if node.log is not None:
                node.log.close()
                node.log = None
        if self._domain_lock is not None:
            self._domain_lock.close()
            self._domain_lock = None

    def _write_session_file(self) -> None:
        info = {'domain': self.domain, 'namespace': self.namespace, 'out': str(self.out),
                'params': str(self.params),
                'localhost_only': self.localhost_only, 'record': self.record,
                'cpu_affinity': self.cpu_affinity, 'foxglove': self.foxglove,
                'robot': self.robot_run.session_info() if self.robot_run else None,
                'nodes': {n.name: {'pid': n.process.pid if n.process else None,
                                   'restarts': n.restarts, 'hung': n.hung,
                                   'parameters': n.parameters,
                                   'cpus': sorted(c) if (c := self.cpus_for(n.name)) is not None
                                   else None}
                          for n in self.nodes},
                'events': self.events}
        # Atomically: tools and tests read it while the session rewrites it.
        tmp = self.out / '.session.json.tmp'
        tmp.write_text(json.dumps(info, indent=2) + '\n')
        os.replace(tmp, self.out / 'session.json')

    def node(self, name: str) -> NodeProcess:
        for node in self.nodes:
            if node.name == name:
                return node
        raise KeyError(name)

    def __enter__(self) -> GinkoSession:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class _Probe:
    """An rclpy context of its own on the session's domain, to ask whether services answer."""

    def __init__(self, domain: int, namespace: str = '') -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions
        import rclpy.executors  # noqa: F401  (used by reset)
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('ginko_session_probe', context=self.context,
                                      namespace=namespace or None)
        self._namespace = namespace
        self._clients: dict = {}

    def ready(self, name: str) -> bool:
        if name in ACTIONS:
            from rclpy.action import ActionClient
            from ginko_msgs.action import NavigateToRegion
            client = self._clients.get(name) or ActionClient(self.node, NavigateToRegion,
                                                             name.lstrip('/'))
            self._clients[name] = client
            return client.wait_for_server(timeout_sec=0.2)
        from ginko_msgs import srv
        kinds = {'/ginko/sim/get_world': srv.GetWorld, '/ginko/sim/reset': srv.Reset,
                 '/ginko/classify': srv.Classify, '/ginko/get_model': srv.GetModel,
                 '/ginko/relearn': srv.Relearn, '/ginko/plan': srv.Plan}
        client = self._clients.get(name) or self.node.create_client(kinds[name],
                                                                    name.lstrip('/'))
        self._clients[name] = client
        return client.wait_for_service(timeout_sec=0.2)

    def wait_for_world(self, timeout: float) -> None:
        """Wait until /ginko/sim/get_world succeeds (the adapter: every sensor has read);
        SessionError with the adapter's reason after ``timeout`` s."""
        from ginko_msgs.srv import GetWorld
        client = self._clients.get('/ginko/sim/get_world') or self.node.create_client(
            GetWorld, 'ginko/sim/get_world')
        executor = self._rclpy.executors.SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        from ginko_ros.calls import call_idempotent
        deadline = time.monotonic() + timeout
        reason = 'no answer'
        try:
            while time.monotonic() < deadline:
                answer = call_idempotent(executor, client, GetWorld.Request(),
                                         max(deadline - time.monotonic(), 0.1), retry_every=2.0)
                if answer is None:
                    break
                if answer.success:
                    return
                reason = answer.message
                time.sleep(0.2)
        finally:
            executor.remove_node(self.node)
        raise SessionError(f'the robot is not ready after {timeout:.0f} s: {reason}')

    def recorder_follows_streams(self) -> bool:
        """Whether the recorder subscribed to the configuration and action streams (it finds
        topics by polling, so it may join a moment after the others)."""
        ns = self._namespace
        recorder = [i for i in self.node.get_subscriptions_info_by_topic(
            f'{ns}/ginko/configuration') if i.node_name == 'ginko_recorder']
        actions = [i for i in self.node.get_subscriptions_info_by_topic(
            f'{ns}/ginko/executed_action') if i.node_name == 'ginko_recorder']
        return bool(recorder and actions)

    def reset(self) -> None:
        """Reset the simulator to its start (a new episode), waiting for the answer."""
        from ginko_msgs.srv import Reset

        from ginko_ros.calls import call_again, spinning
        client = self._clients.get('/ginko/sim/reset') or self.node.create_client(
            Reset, 'ginko/sim/reset')
        executor = self._rclpy.executors.SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        # An answer can be lost right after discovery: asked again every 2 s, three times.
        call_again(client, Reset.Request(), timeout=6.0, retry_every=2.0,
                   wait=spinning(executor))
        executor.remove_node(self.node)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def _die_with_parent() -> None:
    """In the child before exec: get SIGTERM when the session's process dies, even by SIGKILL,
    so that no node outlives its orchestrator (Linux prctl PR_SET_PDEATHSIG)."""
    try:
        import ctypes
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def _param_literal(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return value if value else "''"
    return json.dumps(value)


def _tail(path: Path, lines: int = 15) -> str:
    try:
        return '\n'.join('    ' + line for line in path.read_text(errors='replace')
                         .splitlines()[-lines:])
    except OSError:
        return '    (no log)'


def _importable(module: str) -> bool:
    import importlib.util
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def main(argv: Sequence[str] | None = None) -> int:
    """`ros2 run ginko_commander bringup --out DIR`: the same as `scripts/ginko up`."""
    import argparse
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='runs/bringup')
    parser.add_argument('--domain', type=int)
    parser.add_argument('--world')
    parser.add_argument('--params')
    parser.add_argument('--no-record', action='store_true')
    parser.add_argument('--cpu-affinity', choices=CPU_AFFINITY, default='auto')
    args = parser.parse_args(argv)
    session = GinkoSession(out=args.out, domain=args.domain, world=args.world,
                           params=args.params, record=not args.no_record,
                           cpu_affinity=args.cpu_affinity)
    return run_until_signalled(session, print)


def run_until_signalled(session: GinkoSession, say, on_ready=None) -> int:
    """Start, supervise until SIGINT/SIGTERM, stop; return the exit code."""
    stop = []

    def handler(signum, frame):
        stop.append(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        session.start()
        if on_ready is not None:
            on_ready(session)
        while not stop:
            for line in session.supervise():
                say(line)
            time.sleep(0.2)
    except SessionError as err:
        say(f'error: {err}')
        return 2
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        session.stop()
    say('GINKO stopped')
    return 0
