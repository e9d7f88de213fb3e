"""What the ROS benches share: a bare rclpy service peer, child processes that die with the
bench, and one clear line when the project environment is missing. (Imported by the bench
scripts, which run from this folder: ``python bench/<name>.py``.)"""
from __future__ import annotations

import importlib.util
import signal
from typing import Iterable

# The peer: a bare rclpy std_srvs/Trigger server with a spin_once loop. argv[1]: the service
# name; argv[2] (optional): 'single' (default) or 'multi' (planner_node's executor,
# MultiThreadedExecutor(num_threads=4), to tell the executor's share of the overhead).
BARE_SERVER = r"""
import sys
import rclpy
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from std_srvs.srv import Trigger
kind = sys.argv[2] if len(sys.argv) > 2 else 'single'
rclpy.init()
node = rclpy.create_node('bench_bare_trigger_server_' + kind)


def answer(request, response):
    response.success = True
    return response


node.create_service(Trigger, sys.argv[1], answer)
executor = (MultiThreadedExecutor(num_threads=4) if kind == 'multi'
            else SingleThreadedExecutor())
executor.add_node(node)
try:
    while rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    rclpy.try_shutdown()
"""


class BenchError(Exception):
    """Set-up missing or a process that did not start, answer or stop; the message says why."""


def die_with_parent() -> None:
    """In the child: SIGTERM when the bench dies, even by SIGKILL (Linux PR_SET_PDEATHSIG)."""
    try:
        import ctypes
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def check_modules(modules: Iterable[tuple[str, str]]) -> None:
    """Raise BenchError with one clear line when a ``(module, what)`` is not importable."""
    for module, what in modules:
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise BenchError(f'{what} is not importable: run in the project environment, '
                             'e.g. `eval "$(scripts/ginko env)"` first (and `scripts/ginko '
                             'setup` once)')


def check_domain(parser, domain: int) -> None:
    """``parser.error`` (one usage line, exit 2) for a ROS_DOMAIN_ID Fast DDS cannot open."""
    if not 0 <= domain <= 232:
        parser.error(f'--domain must be 0..232 (Fast DDS limit), got {domain}')


def stop_on_signals() -> None:
    """SIGTERM and SIGINT raise KeyboardInterrupt, so the bench's ``finally`` ends its children
    (SIGINT even when the bench was started with it ignored, as from a background shell)."""
    def on_sigterm(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_sigterm)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def acquire_domain(domain: int):
    """The project's lock on ``domain`` (``ginko_commander.session``), or BenchError saying who
    holds it; close the returned lock to release it."""
    from ginko_commander.session import SessionError
    from ginko_commander.session import acquire_domain as acquire
    try:
        return acquire(domain)[1]
    except SessionError as err:
        raise BenchError(str(err)) from None


class BenchNode:
    """One private rclpy context, node and single-threaded executor of a bench process, on
    ``domain`` and with rclpy's signal handlers off (the bench handles SIGINT and SIGTERM)."""

    def __init__(self, domain: int, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
