"""ROS 2 adapters of euler_flow: flow_node hosts any aerodynamic model of the registry."""
