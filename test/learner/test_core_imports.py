"""The learning core is pure Python/numpy: importing it must not pull in ROS."""
from __future__ import annotations

import subprocess
import sys

CORE = ('ginko_learner.errors', 'ginko_learner.box', 'ginko_learner.regions',
        'ginko_learner.behaviour', 'ginko_learner.pls', 'ginko_learner.memory',
        'ginko_learner.initial_model')


def test_importing_the_learning_core_leaves_rclpy_and_ginko_msgs_out_of_sys_modules():
    code = ('import sys\n'
            f'for name in {CORE!r}:\n'
            '    __import__(name)\n'
            "leaked = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'ginko_msgs', 'rosidl_runtime_py'))\n"
            'print(leaked)\n'
            'sys.exit(1 if leaked else 0)\n')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
