"""ROS 2 launch of one Turtlebot3 for asyncscan: the robot, the RealSense, Nav2 on a map, and the agent.

    source /opt/ros/jazzy/setup.bash
    export TURTLEBOT3_MODEL=waffle_pi ROS_DOMAIN_ID=30
    ros2 launch /opt/asyncscan/deploy/robots/asyncscan_agent.launch.py robot_id:=tb3_1 \\
        connect:=tls/router.lab.example:7447 mission_id:=lab1 map:=/etc/asyncscan/lab_map.yaml \\
        zenoh_config:=/etc/asyncscan/agent-tls.json5 agent_config:=/etc/asyncscan/turtlebot3.toml

Started pieces (each can be turned off, e.g. ``robot:=false`` when turtlebot3_bringup already runs):

* ``turtlebot3_bringup/robot.launch.py``: motors, LDS lidar on ``/scan``, robot_state_publisher (TF);
* ``realsense2_camera/rs_launch.py``: depth only, 640x480 at 15 Hz, no point cloud;
* ``nav2_bringup/bringup_launch.py``: map server + AMCL on the shared map, planner, controller,
  behaviours (Spin), bt_navigator (NavigateThroughPoses);
* ``asyncscan agent --driver ros2``: respawned if it exits; it waits for TF, the sensors and Nav2.

Every robot of a fleet uses the same map file, so that their ``map`` frames, and the center's
coordinates, are one. Use it instead of the systemd unit, or the unit instead of the agent part here.
"""

from __future__ import annotations

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, IncludeLaunchDescription
from launch.conditions import IfCondition
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.substitutions import FindPackageShare

ARGUMENTS = {
    "robot_id": ("tb3_1", "asyncscan robot id (= the CN of the robot's TLS certificate)"),
    "mission_id": ("mission", "mission id, the same as the center's"),
    "connect": ("tls/router.lab.example:7447", "Zenoh router endpoint"),
    "zenoh_config": ("/etc/asyncscan/agent-tls.json5", "Zenoh client config (TLS certificates); empty for none"),
    "agent_config": ("/etc/asyncscan/turtlebot3.toml", "[ros2] and [agent] settings; empty for the defaults"),
    "asyncscan": ("/opt/asyncscan/.venv/bin/asyncscan", "the asyncscan executable"),
    "map": ("/etc/asyncscan/map.yaml", "the fleet's shared map (nav2 map_server yaml)"),
    "params_file": (PathJoinSubstitution([FindPackageShare("nav2_bringup"), "params", "nav2_params.yaml"]),
                    "Nav2 parameters (e.g. turtlebot3_navigation2's param file of your model)"),
    "use_sim_time": ("false", "true under Gazebo"),
    "robot": ("true", "start turtlebot3_bringup robot.launch.py"),
    "camera": ("true", "start the RealSense driver"),
    "nav2": ("true", "start Nav2"),
}


def _include(package: str, launch_file: str, condition: str, **arguments: object) -> IncludeLaunchDescription:
    """A package's launch file, looked up only when its condition holds (so it may be absent otherwise)."""
    path = PathJoinSubstitution([FindPackageShare(package), "launch", launch_file])
    return IncludeLaunchDescription(PythonLaunchDescriptionSource(path), condition=IfCondition(LaunchConfiguration(condition)),
                                    launch_arguments=list(arguments.items()))


def generate_launch_description() -> LaunchDescription:
    arg = {name: LaunchConfiguration(name) for name in ARGUMENTS}
    description: list = [DeclareLaunchArgument(name, default_value=default, description=text)
                         for name, (default, text) in ARGUMENTS.items()]
    description += [
        _include("turtlebot3_bringup", "robot.launch.py", "robot", use_sim_time=arg["use_sim_time"]),
        _include("realsense2_camera", "rs_launch.py", "camera", **{
            "enable_color": "false", "enable_depth": "true", "pointcloud.enable": "false",
            "depth_module.depth_profile": "640x480x15",
        }),
        _include("nav2_bringup", "bringup_launch.py", "nav2", map=arg["map"], use_sim_time=arg["use_sim_time"],
                 autostart="true", params_file=arg["params_file"]),
        ExecuteProcess(
            name="asyncscan_agent",
            cmd=[arg["asyncscan"], "agent", "--robot-id", arg["robot_id"], "--driver", "ros2", "--mode", "client",
                 "--connect", arg["connect"], "--mission-id", arg["mission_id"],
                 "--zenoh-config", arg["zenoh_config"], "--config", arg["agent_config"]],
            output="screen", respawn=True, respawn_delay=5.0, sigterm_timeout="15",
        ),
    ]
    return LaunchDescription(description)
