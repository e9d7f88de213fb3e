"""Start, supervise and script a GINKO node graph from Python."""
from setuptools import find_packages, setup

package_name = 'ginko_commander'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/params', ['params/default.yaml', 'params/paper.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='GINKO developers',
    maintainer_email='ginko@example.com',
    description='Start, supervise and script a GINKO node graph from Python.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bringup = ginko_commander.session:main',
        ],
    },
)
