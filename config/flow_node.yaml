# Parameters of flow_node (aeroharvest-flow --params config/flow_node.yaml); defaults shown.
flow_node:
  aero: strip           # aerodynamic model
  section: {}           # must match structure_node's section
  dt: 0.2               # must match structure_node's dt
  peer_timeout: 10.0
  startup_timeout: 60.0
