# Run information (transient local): who runs, with which parameters and software.
std_msgs/Header header
string node
string role               # structure, flow, recorder, replay
string parameters_json
string version
string git_commit
