# Parameters of structure_node, the ROS 2 way:
#   aeroharvest-structure --ros-args --params-file config/structure_node.yaml [-p ustar:=7.5]
# The paper's construction point; every parameter is optional and these are the defaults
# (a ROS 2 client, e.g. `ros2 param describe /structure_node NAME` where ros2cli is installed, gives
# each one's description and range).
structure_node:
  ros__parameters:
    ustar: 7.0            # reduced velocity U*
    mount: plunge         # none, plunge, pitch or flap
    chi: 0.2              # coupling
    r: 1.0                # load resistance R C_p omega_alpha
    # section:            # overrides of the section, e.g.
    #   mu: 80.0
    #   beta_alpha: 50.0
    dt: 0.2               # window = BDF2 step in tau
    t_end: 3000.0
    alpha0: 0.01          # initial pitch disturbance, rad
    coupling: implicit    # explicit or implicit
    accel: newton         # none, aitken, iqn-ils or newton (implicit only)
    # tol: 1.0e-5         # newton: the loads' predicted change (default 1e-5); the others: the interface
                          # residual |f_out - f_in| / |f_out| (default 1e-10)
    max_iterations: 50
    peer_timeout: 10.0    # seconds to wait for flow_node's answer
    startup_timeout: 60.0
    # wait_ready: [recorder, rom_node]   # nodes whose ready event the first window waits for (default none)
    # wait_done: [rom_node]              # nodes whose done event the end of the run waits for (default none)
    progress_every: 500   # windows between progress lines
    checkpoint_every: 100 # windows between checkpoints in the run folder (0: only the run's last window)
    resume_window: 0      # continue from the checkpoints of this window (aeroharvest cosim --resume sets it)
