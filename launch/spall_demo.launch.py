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

"""Start the bearing simulator and the spall estimator on the Table 1 bearing."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory('spall_estimator')
    default_params = os.path.join(share, 'config', 'table1.yaml')
    params = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameter file with the bearing'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of this bearing (one per bearing)'),
        Node(package='spall_estimator', executable='simulator', name='bearing_simulator',
             namespace=namespace, parameters=[params], output='screen'),
        Node(package='spall_estimator', executable='estimator', name='spall_estimator',
             namespace=namespace, parameters=[params], output='screen'),
    ])
