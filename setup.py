# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""ament_python package: works with colcon (ros2 run) and with pip (.venv/bin)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'motion_cueing'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(include=['motion_cueing', 'motion_cueing.*',
                                    'workspace_limits', 'workspace_limits.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/flightgear', glob('config/flightgear/*.xml')),
        ('share/' + package_name + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + package_name + '/config/rviz', glob('config/rviz/*.rviz')),
        ('share/' + package_name + '/scenarios', glob('motion_cueing/flight/scenarios/*.yaml')),
    ],
    package_data={'motion_cueing.flight': ['scenarios/*.yaml']},
    install_requires=['setuptools', 'numpy', 'numba', 'rosbags', 'matplotlib', 'PyYAML',
                      'scipy', 'osqp'],
    extras_require={'flight': ['jsbsim']},
    zip_safe=True,
    maintainer='motion_cueing maintainers',
    maintainer_email='maintainers@motion-cueing.invalid',
    description='Airplane simulator motion cueing and dynamic workspace limits (ROS 2).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'motion_cueing_offline = motion_cueing.offline.cli:main',
            'motion_cueing_sim = motion_cueing.nodes.startup:motion_cueing_sim',
            'cueing_node = motion_cueing.nodes.startup:cueing_node',
            'platform_sim_node = motion_cueing.nodes.startup:platform_sim_node',
            'inverse_kinematics_node = motion_cueing.nodes.startup:inverse_kinematics_node',
            'workspace_limits_node = motion_cueing.nodes.startup:workspace_limits_node',
            'perception_node = motion_cueing.nodes.startup:perception_node',
            'flight_signal_node = motion_cueing.nodes.startup:flight_signal_node',
            'flight_bridge_node = motion_cueing.nodes.startup:flight_bridge_node',
            'bag_recorder = motion_cueing.nodes.startup:bag_recorder',
            'bag_player = motion_cueing.nodes.startup:bag_player',
            'motion_monitor_node = motion_cueing.nodes.startup:motion_monitor_node',
            'motion_driver_node = motion_cueing.nodes.startup:motion_driver_node',
            'visualization_node = motion_cueing.nodes.startup:visualization_node',
            'workspace_limits_report = workspace_limits.report.cli:main',
            'motion_cueing_omct = motion_cueing.omct.cli:main',
            'motion_cueing_tune = motion_cueing.tuning.cli:main',
            'bag_recover = workspace_limits.io.recover_cli:main',
            'motion_cueing_geometry = motion_cueing.rig.cli:main',
        ],
    },
)
