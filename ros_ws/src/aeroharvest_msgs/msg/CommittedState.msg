# The committed state at the end of one window (one BDF2 step), published by structure_node.
std_msgs/Header header
uint64 step
float64 tau
float64[3] q                 # xi, alpha, delta
float64[3] qd
float64 v                    # scaled transducer voltage
float64 power                # instantaneous power chi v^2 / r, own reference
float64[3] f                 # loads used in the committed step
uint32 coupling_iterations   # exchanges in this window
float64 interface_residual   # relative change of the loads in the last exchange
