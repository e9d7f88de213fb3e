"""The offline modules never import rclpy: `ginko bag` and relearn run with plain Python."""
from __future__ import annotations

import subprocess
import sys

PURE = ['ginko_bag', 'ginko_bag.errors', 'ginko_bag.schemas', 'ginko_bag.metadata',
        'ginko_bag.writer', 'ginko_bag.reader', 'ginko_bag.repair', 'ginko_bag.info',
        'ginko_bag.status']


def test_pure_modules_leave_rclpy_out_of_sys_modules() -> None:
    code = ('import sys\n'
            f'for name in {PURE!r}:\n'
            '    __import__(name)\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in '
            '{"rclpy", "std_msgs", "rcl_interfaces"})\n'
            'print(",".join(bad))\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ''
