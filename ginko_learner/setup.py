"""GINKO's induction component."""
from setuptools import find_packages, setup

package_name = 'ginko_learner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='GINKO developers',
    maintainer_email='ginko@example.com',
    description='GINKO's induction component.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'qualitative = ginko_learner.qualitative:main',
            'behaviours, = ginko_learner.behaviours,:main',
            'PLS = ginko_learner.PLS:main',
            'induction = ginko_learner.induction:main',
            'and = ginko_learner.and:main',
            'the = ginko_learner.the:main',
            'region = ginko_learner.region:main',
            'memory = ginko_learner.memory:main',
            'of = ginko_learner.of:main',
            'characteristic = ginko_learner.characteristic:main',
            'regions:learner_node = ginko_learner.regions:learner_node:main',
        ],
    },
)
