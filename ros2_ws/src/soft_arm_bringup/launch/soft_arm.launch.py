"""ros2 launch soft_arm_bringup soft_arm.launch.py params_file:=<graph_params.yaml>

The same graph as the project's own launcher (soft_arm_bringup.launcher) for full ROS 2
installs: simulator, target, outer loop, inner loop, plus `ros2 bag record -s mcap` of every
soft_arm topic and /clock. Generate a params file from a scenario with
    python -m soft_arm_bringup.graph_params <scenario.yaml> > graph_params.yaml
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    params = LaunchConfiguration("params_file")
    bag = LaunchConfiguration("bag")
    sim = Node(package="soft_arm_sim", executable="sim_node", name="soft_arm_sim", parameters=[params],
               output="screen")
    nodes = [
        Node(package="soft_arm_control", executable="target_node", name="soft_arm_target", parameters=[params]),
        Node(package="soft_arm_control", executable="outer_loop_node", name="soft_arm_outer_loop",
             parameters=[params]),
        Node(package="soft_arm_control", executable="inner_loop_node", name="soft_arm_inner_loop",
             parameters=[params]),
        sim,
    ]
    record = ExecuteProcess(cmd=["ros2", "bag", "record", "-s", "mcap", "-o", bag, "--use-sim-time",
                                 "--regex", "^/soft_arm/.*|^/clock$"], output="screen")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", description="graph parameter file (see docstring)"),
        DeclareLaunchArgument("bag", default_value="soft_arm_bag"),
        record, *nodes,
        # The run is over when the simulator exits: stop the rest (the recorder closes its bag).
        RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=[Shutdown(reason="simulation finished")])),
    ])
