# Motion of the section sent by structure_node to flow_node: one coupling iteration of one window.
# header.stamp is the sim time tau at the end of the window (tau = U t / b, in the seconds field).
std_msgs/Header header
uint64 step          # index n+1 of the time level being solved; 0 is the start-up handshake
uint32 iteration     # coupling iteration within the window, from 0
float64 tau          # sim time at the end of the window
float64[3] q         # xi, alpha, delta
float64[3] qd        # their tau-derivatives
bool jacobian        # interface Newton: answer with dL/d(q, qd) (Loads.jacobian)
float64[6] shift     # interface Newton, iteration 0 of a window: the previous window's accepted (q, qd) less
                     # the last motion sent for it, by which flow_node moves its trial before committing it
                     # (dw/dm shift); zero otherwise
