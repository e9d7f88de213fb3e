"""Orthogonal-Qualitative Backprojection (OQB) planner, plan service and navigation action server
of GINKO."""
import os
import sys

from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

package_name = 'ginko_planner'
# colcon --symlink-install runs this file from the build directory with only the package and its
# data linked there: name the C source by where this file really is
HERE = os.path.dirname(os.path.realpath(__file__))


class OptionalBuildExt(build_ext):
    """Build the compiled OQB search if the machine can; without it the planner runs the same
    search in Python (ginko_planner.oqb), only slower, so a missing compiler or missing Python
    headers warn instead of failing the package."""

    def run(self):
        try:
            super().run()
        except Exception as err:  # noqa: BLE001 - any build failure leaves the Python search
            self._warn(err)

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as err:  # noqa: BLE001
            self._warn(err)

    @staticmethod
    def _warn(err):
        print(f'WARNING: ginko_planner: the compiled OQB search was not built ({err}); the '
              'planner will use the same search in Python, about 15x slower. Install a C '
              'compiler and the Python headers (python3-dev) and rebuild to get it.',
              file=sys.stderr)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    ext_modules=[Extension('ginko_planner._oqb_native',
                           [os.path.join(HERE, 'src', 'oqb_native.c')],
                           extra_compile_args=['-O3'] if sys.platform != 'win32' else [])],
    cmdclass={'build_ext': OptionalBuildExt},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='GINKO developers',
    maintainer_email='ginko@example.com',
    description='Orthogonal-Qualitative Backprojection (OQB) planner, plan service and '
                'navigation action server of GINKO.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner_node = ginko_planner.planner_node:main',
        ],
    },
)
