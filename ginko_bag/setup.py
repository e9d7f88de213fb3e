"""rosbag2-layout MCAP bags for GINKO runs: recorder node, writer, reader, repair and info."""
from setuptools import find_packages, setup

package_name = 'ginko_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'mcap>=1.1', 'rosbags>=0.10', 'PyYAML'],
    zip_safe=True,
    maintainer='GINKO developers',
    maintainer_email='ginko@example.com',
    description='rosbag2-layout MCAP bags for GINKO runs: recorder node, writer, reader, repair '
                'and info.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = ginko_bag.recorder_node:main',
            'foxglove_node = ginko_bag.foxglove_node:main',
        ],
    },
)
