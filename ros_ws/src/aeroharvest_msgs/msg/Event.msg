# Life-cycle events: ready, end (normal end of the run) or fault (the run stops; detail says why).
std_msgs/Header header
string node
string kind
uint64 step
string detail
