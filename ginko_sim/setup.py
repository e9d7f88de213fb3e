"""Simulated 2-DOF robot and sensors on pymunk, publishing GINKO configurations."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'ginko_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/worlds', sorted(glob('worlds/*.yaml'))),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='GINKO developers',
    maintainer_email='ginko@example.com',
    description='Simulated 2-DOF robot and sensors on pymunk, publishing GINKO configurations.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = ginko_sim.sim_node:main',
        ],
    },
)
