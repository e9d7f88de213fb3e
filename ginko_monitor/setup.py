"""Simple and reactive plan monitors and the random-wander explorer of GINKO."""
from setuptools import find_packages, setup

package_name = 'ginko_monitor'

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
    description='Simple and reactive plan monitors and the random-wander explorer of GINKO.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'monitor_node = ginko_monitor.monitor_node:main',
            'explorer_node = ginko_monitor.explorer_node:main',
        ],
    },
)
