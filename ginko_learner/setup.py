"""Induction component of GINKO: qualitative behaviours, PLS induction and the region memory of
characteristic regions."""
import os
import sys

from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

package_name = 'ginko_learner'
# colcon --symlink-install runs this file from the build directory with only the package and its
# data linked there: name the C source by where this file really is
HERE = os.path.dirname(os.path.realpath(__file__))


class OptionalBuildExt(build_ext):
    """Build the compiled PLS split search if the machine can; without it fit_pls runs the same
    search in Python (ginko_learner.pls), only slower, so a missing compiler or missing Python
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
        print(f'WARNING: ginko_learner: the compiled PLS split search was not built ({err}); '
              'PLS will use the same search in Python, 3-10x slower. Install a C compiler '
              'and the Python headers (python3-dev) and rebuild to get it.', file=sys.stderr)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # -ffp-contract=off: no fused multiply-adds, which round differently from numpy
    ext_modules=[Extension('ginko_learner._pls_native',
                           [os.path.join(HERE, 'src', 'pls_native.c')],
                           extra_compile_args=(['-O3', '-ffp-contract=off']
                                               if sys.platform != 'win32' else []))],
    cmdclass={'build_ext': OptionalBuildExt},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         ['config/initial_model.yaml', 'config/initial_model_ranges.yaml',
          'config/initial_model_diffdrive.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='GINKO developers',
    maintainer_email='ginko@example.com',
    description='Induction component of GINKO: qualitative behaviours, PLS induction and the '
                'region memory of characteristic regions.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'learner_node = ginko_learner.learner_node:main',
        ],
    },
)
