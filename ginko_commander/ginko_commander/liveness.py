"""When a node has stopped answering: the supervisor's hung-node check (ours, issue 17 item 5).

A dead node is easy to see (its process exited); a hung one is not: a SIGSTOPped or deadlocked
process holds its ROS endpoints, so the graph still lists its services and topics while
nothing answers. The check here is two-fold:

* the process state (``/proc/PID/stat``): ``T`` (stopped by a signal) or ``t`` (stopped by a
  tracer) for ``stopped_after`` seconds is hung: no node of ours stops itself;
* a ROS 2 liveliness probe (``ParameterProbe`` in ``session``): every rclpy node answers its
  ``list_parameters`` service from its executor, so a node whose executor has not answered for
  ``silent_after`` seconds is hung even though it runs (a deadlock, a callback that never
  returns). That window is long, as a node may legitimately spend seconds in one callback.

The supervisor kills a hung node (SIGKILL) and restarts it as it restarts a dead one.

>>> watch = Watchdog(stopped_after=2.0)
>>> watch.verdict('ginko_sim', 'T', now=10.0), watch.verdict('ginko_sim', 'T', now=12.5)
('', 'stopped (process state T) for 2.5 s')
>>> watch.verdict('ginko_sim', 'S', now=13.0)
''
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

STOPPED_STATES = frozenset('Tt')


def process_state(pid: int) -> str:
    """The one-letter state of a process (``R``, ``S``, ``T``, ...); '' if it is gone."""
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return ''
    # the name (field 2) is in parentheses and may hold spaces; the state follows it
    return text[text.rfind(')') + 2:][:1]


class Watchdog:
    """Per node, since when it has looked hung; ``verdict`` says when that is long enough.

    Args:
        stopped_after: Seconds a process may be stopped before it is hung.
        silent_after: Seconds a node's executor may leave its liveliness probe unanswered.
    """

    def __init__(self, *, stopped_after: float = 2.0, silent_after: float = 20.0) -> None:
        self.stopped_after = stopped_after
        self.silent_after = silent_after
        self._stopped_since: dict[str, float] = {}

    def verdict(self, name: str, state: str, *, now: float,
                silent_for: float = 0.0) -> str:
        """Why the node is hung, or '' while it is not (yet)."""
        if state in STOPPED_STATES:
            since = self._stopped_since.setdefault(name, now)
            if now - since >= self.stopped_after:
                return f'stopped (process state {state}) for {now - since:.1f} s'
        else:
            self._stopped_since.pop(name, None)
        if silent_for >= self.silent_after:
            return f'no answer to its liveliness probe for {silent_for:.1f} s'
        return ''

    def forget(self, name: str) -> None:
        """A node was restarted: its clock starts again."""
        self._stopped_since.pop(name, None)


class ParameterProbe:
    """The liveliness probe: each node's ``list_parameters`` service, asked once a second.

    Every rclpy node serves it from its own executor, so an answer means the node's executor
    runs; how long a node has gone without answering since its last answer is ``silent_for``
    (0 until it first answers after a start: a learner restoring a long journal is not hung).
    Lost answers are asked again (a request unanswered for ``ask_every`` s is replaced).

    Args:
        domain: The session's ROS domain.
        ask_every: Seconds between requests to one node.
    """

    def __init__(self, domain: int, *, ask_every: float = 1.0) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('ginko_session_liveliness', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.ask_every = ask_every
        self._clients: dict[str, Any] = {}
        self._asked: dict[str, tuple[float, Any]] = {}
        self._answered: dict[str, float] = {}

    def _client(self, name: str):
        from rcl_interfaces.srv import ListParameters

        client = self._clients.get(name)
        if client is None:
            services = [s for s, _ in self.node.get_service_names_and_types()
                        if s.endswith(f'/{name}/list_parameters')]
            if not services:
                return None
            client = self.node.create_client(ListParameters, services[0])
            self._clients[name] = client
        return client

    def start(self, name: str) -> None:
        """A node (re)started: its silence counts from its first answer."""
        self._answered.pop(name, None)
        self._asked.pop(name, None)
        client = self._clients.pop(name, None)
        if client is not None:
            self.node.destroy_client(client)

    def silent_for(self, name: str, now: float) -> float:
        """Seconds since the node last answered (asking it again when due)."""
        from rcl_interfaces.srv import ListParameters

        self.executor.spin_once(timeout_sec=0.0)
        asked = self._asked.get(name)
        if asked is not None and asked[1].done():
            self._answered[name] = now
            self._asked.pop(name)
            asked = None
        if asked is None or now - asked[0] >= self.ask_every:
            client = self._client(name)
            if client is not None and client.service_is_ready():
                self._asked[name] = (now, client.call_async(ListParameters.Request(depth=1)))
        answered = self._answered.get(name)
        return 0.0 if answered is None else now - answered

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
