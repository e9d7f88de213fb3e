"""Orthogonal-Qualitative Backprojection (OQB) planner, plan service and navigation action server of GINKO."""
from setuptools import find_packages, setup

package_name = 'ginko_planner'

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
    description='Orthogonal-Qualitative Backprojection (OQB) planner, plan service and navigation action server of GINKO.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner_node = ginko_planner.planner_node:main',
        ],
    },
)
