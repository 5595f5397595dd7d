"""ros2 launch soft_arm_bringup soft_arm.launch.py params_file:=<graph_params.yaml> [bag:=DIR]

The same graph as the project's own launcher (soft_arm_bringup.launcher), made from the same
definition (soft_arm_bringup.graph.NODES) for full ROS 2 installs: simulator, target, outer loop,
inner loop and the recorder node, in the /soft_arm namespace. Generate a parameter file with
    python -m soft_arm_bringup.graph params <scenario.yaml> --record > graph_params.yaml
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from soft_arm_bringup.graph import NODES, RECORDER_NODE, SIM_NODE
from soft_arm_common.names import NAMESPACE


def generate_launch_description():
    params = LaunchConfiguration("params_file")
    actions = {}
    for n in NODES:
        extra = [{"output": LaunchConfiguration("bag")}] if n is RECORDER_NODE else []
        actions[n.name] = Node(package=n.package, executable=n.executable, name=n.name, namespace=NAMESPACE,
                               parameters=[params, *extra], output="screen" if n is SIM_NODE else "log")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", description="graph parameter file (see docstring)"),
        DeclareLaunchArgument("bag", default_value="soft_arm_bag"),
        *actions.values(),
        # The run is over when the simulator exits: stop the rest (the recorder closes its bag).
        RegisterEventHandler(OnProcessExit(target_action=actions[SIM_NODE.name],
                                           on_exit=[Shutdown(reason="simulation finished")])),
    ])
