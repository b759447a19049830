# Published once (transient local) by flow_node when it is ready: what the structure needs to know.
std_msgs/Header header
string model              # aerodynamic model name, e.g. strip
uint32 n_states           # number of aerodynamic states
float64[9] mass           # M_a, row-major: terms the model folds into the normalised structure
float64[9] damping        # C_a
float64[9] stiffness      # K_a
string parameters_json
