"""Helpers the tests share, importable as ``helpers`` (pytest.ini puts test/ on the path).

Fixtures stay in the conftest files; what a test module calls by name lives here:

- ``helpers.cli``: run ``scripts/ginko`` as a user would.
- ``helpers.streams``: recorded streams of a run, a simulated live learner, bags of them.
- ``helpers.processes``: what the reliability tests read about node processes.
- ``helpers.planner_world``: the default world as exact geometry, a correct model of it, a
  stand-in tree learner, and running a plan in that world.
- ``helpers.purity``: which modules are pure and what they must leave out of ``sys.modules``.
"""
