# Generalised aerodynamic loads returned by flow_node for one Motion (same step and iteration).
std_msgs/Header header
uint64 step
uint32 iteration
float64 tau
float64[3] f              # loads on xi, alpha, delta, normalised per freedom, beyond the folded terms
uint32 flow_iterations    # Newton iterations of the flow's own solve over the window
float64 flow_update       # max-norm of Newton's last update in that solve (the handshake: 0)
float64[] jacobian        # dL/d(q, qd) of this answer, 3 x 6 row-major, where the Motion asked for it; else empty
