# Copyright 2026 spall_estimator maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Monitor a drivetrain: one estimator process serving every bearing, optionally simulated.

    ros2 launch spall_estimator drivetrain.launch.py bearings:=wheel_fl,wheel_fr
        params_file:=site.yaml simulate:=true [bearings_per_simulator:=4]

``bearings`` is a comma-separated list of names; each becomes a namespace
(``/wheel_fl/accel``, ``/wheel_fl/spall/width``, ...). The params file's ``/**``
section applies to every bearing, a ``/<name>/spall_estimator`` section to one.
With ``simulate:=true`` simulator processes simulate every bearing, publishing its
``accel`` and ``joint_states`` (a ``/<name>/bearing_simulator`` section sets its spall),
``bearings_per_simulator`` bearings to a process (a process is one Python thread, one
core: a general-model bearing at real time takes about a fifth of one): two processes
for a drivetrain of four, three for eight.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    names = [n.strip() for n in LaunchConfiguration('bearings').perform(context).split(',')
             if n.strip()]
    params = LaunchConfiguration('params_file').perform(context)
    if not names:
        raise RuntimeError('bearings: give at least one name, e.g. bearings:=wheel_fl,wheel_fr')
    per = LaunchConfiguration('bearings_per_simulator').perform(context).strip()
    if not per.isdigit() or int(per) < 1:
        raise RuntimeError(f'bearings_per_simulator: give a whole number of at least 1, '
                           f'not {per!r}')
    groups = [names[k:k + int(per)] for k in range(0, len(names), int(per))]
    actions = [Node(package='spall_estimator', executable='estimator', name='spall_estimator',
                    parameters=[params, {'bearings': names}], output='screen')]
    actions += [Node(package='spall_estimator', executable='simulator',
                     name='bearing_simulator', parameters=[params, {'bearings': group}],
                     output='screen', condition=IfCondition(LaunchConfiguration('simulate')))
                for group in groups]
    return actions


def generate_launch_description():
    share = get_package_share_directory('spall_estimator')
    default_params = os.path.join(share, 'config', 'table1.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('bearings', default_value='wheel_fl,wheel_fr,wheel_rl,wheel_rr',
                              description='comma-separated names of the bearings'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameter file: the bearing (/**) and '
                              'per-bearing sections (/<name>/spall_estimator)'),
        DeclareLaunchArgument('simulate', default_value='false',
                              description='also simulate every bearing'),
        DeclareLaunchArgument('bearings_per_simulator', default_value='4',
                              description='bearings one simulator process serves [1]'),
        OpaqueFunction(function=_nodes),
    ])
