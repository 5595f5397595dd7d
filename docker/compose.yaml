# One service per node plus `ros2 bag record -s mcap`, on the image of docker/Dockerfile.
# Not exercised by CI (no Docker engine on the CI machines). Usage:
#   docker compose -f docker/compose.yaml up --abort-on-container-exit
# Parameters: /soft_arm/params/graph_params.yaml, generated at image build from
# scenarios/paper_damped.yaml (override SCENARIO at build time). Bags land in ./runs/bag.
x-node: &node
  image: soft_arm:jazzy
  build: {context: .., dockerfile: docker/Dockerfile}
  network_mode: host
  ipc: host
  environment:
    ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
services:
  recorder:
    <<: *node
    command: ros2 bag record -s mcap -o /runs/bag --use-sim-time --regex "^/soft_arm/.*|^/clock$"
    volumes: ["../runs:/runs"]
  target:
    <<: *node
    command: ros2 run soft_arm_control target_node --ros-args --params-file /soft_arm/params/graph_params.yaml
  outer_loop:
    <<: *node
    command: ros2 run soft_arm_control outer_loop_node --ros-args --params-file /soft_arm/params/graph_params.yaml
  inner_loop:
    <<: *node
    command: ros2 run soft_arm_control inner_loop_node --ros-args --params-file /soft_arm/params/graph_params.yaml
  sim:
    <<: *node
    depends_on: [recorder, target, outer_loop, inner_loop]
    command: ros2 run soft_arm_sim sim_node --ros-args --params-file /soft_arm/params/graph_params.yaml
