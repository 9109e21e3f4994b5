"""Launch the sportscal detector and calibrator nodes with one parameter file.

    ros2 launch sportscal_ros sportscal.launch.py
    ros2 launch sportscal_ros sportscal.launch.py namespace:=cam2 compressed:=false \
        database:=/path/to/db.npz params_file:=/path/to/sportscal.yaml

The defaults (``namespace:=camera compressed:=true``) match the bundled bags and
``sportscal-bag from-video``: the detector reads ``/camera/image/compressed``, so playing
``bags/soccer_synthetic`` needs no arguments. Topics are relative: with ``namespace:=cam2
compressed:=false`` the detector reads ``/cam2/image`` and the calibrator publishes
``/cam2/camera_pose`` ... (msg_docs/detector.md, msg_docs/calibrator.md). Both nodes get the same parameter file; the
launch arguments below override its values. Other ROS tools exchanging multi-MB images with
the nodes should use the same Fast DDS profile (config/fastdds_shm.xml, set here for the nodes).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import EnvironmentVariable, LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'sportscal_ros'


def generate_launch_description():
    share = get_package_share_directory(PACKAGE)
    default_params = os.path.join(share, 'config', 'sportscal.yaml')
    profile = os.path.join(share, 'config', 'fastdds_shm.xml')

    args = [
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameter YAML of both nodes'),
        DeclareLaunchArgument('namespace', default_value='camera',
                              description='namespace of both nodes (one per camera; the '
                                          'bundled bags: camera)'),
        DeclareLaunchArgument('compressed', default_value='true',
                              description='true: subscribe image/compressed (the bundled '
                                          'bags), false: image'),
        DeclareLaunchArgument('database', default_value='',
                              description='feature-pose database (.npz); empty: the default'),
        DeclareLaunchArgument('use_sportscal_dds_profile', default_value='true',
                              description='point Fast DDS at config/fastdds_shm.xml unless '
                                          'FASTRTPS_DEFAULT_PROFILES_FILE is set'),
    ]
    params = [LaunchConfiguration('params_file'),
              {'compressed': LaunchConfiguration('compressed')}]
    # Keep the user's profile if one is set, else use the packaged one (large images over SHM).
    dds = [SetEnvironmentVariable(
        'FASTRTPS_DEFAULT_PROFILES_FILE',
        EnvironmentVariable('FASTRTPS_DEFAULT_PROFILES_FILE', default_value=profile),
        condition=IfCondition(LaunchConfiguration('use_sportscal_dds_profile')))]

    detector = Node(package=PACKAGE, executable='detector', name='detector',
                    namespace=LaunchConfiguration('namespace'), parameters=params,
                    output='screen', emulate_tty=True)
    calibrator_with_db = Node(
        package=PACKAGE, executable='calibrator', name='calibrator',
        namespace=LaunchConfiguration('namespace'),
        parameters=params + [{'database': LaunchConfiguration('database')}],
        output='screen', emulate_tty=True,
        condition=UnlessCondition(_is_empty('database')))
    calibrator = Node(
        package=PACKAGE, executable='calibrator', name='calibrator',
        namespace=LaunchConfiguration('namespace'), parameters=params,
        output='screen', emulate_tty=True,
        condition=IfCondition(_is_empty('database')))
    return LaunchDescription(args + dds + [detector, calibrator_with_db, calibrator])


def _is_empty(name):
    from launch.substitutions import PythonExpression
    return PythonExpression(["'", LaunchConfiguration(name), "' == ''"])
