# The gust that drives the section in one window, published by flow_node once per window when the
# run has a gust (aero_struct.gust; its SPEC is in flow_node's RunInfo parameters): the recording's
# excitation. header.stamp is the sim time tau at the end of the window.
std_msgs/Header header
uint64 step          # the window (the time level n+1 its Motion solves)
float64 tau          # sim time at the end of the window
float64 w_g          # w_G/U of the air reaching the leading edge at tau
