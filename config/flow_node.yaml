# Parameters of flow_node, the ROS 2 way:
#   aeroharvest-flow --ros-args --params-file config/flow_node.yaml [-p aero:=euler]
# Every parameter is optional and these are the defaults.
flow_node:
  ros__parameters:
    aero: strip           # aerodynamic model: strip or euler
    # section:            # must match structure_node's section
    #   mu: 80.0
    dt: 0.2               # must match structure_node's dt
    # mach: 0.1           # euler only (default 0.10)
    # mesh: 96x32         # euler only (default 96x32)
    # far_field: freestream   # euler only: freestream, vortex or wake
    # gust: "1-cos:amp=0.01,length=20,start=10"
    peer_timeout: 10.0
    startup_timeout: 60.0
    checkpoint_every: 100 # windows between checkpoints in the run folder (0: only the run's last window)
    resume_window: 0      # continue from the checkpoints of this window (aeroharvest cosim --resume sets it)
