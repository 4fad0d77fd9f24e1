# Something the world process saw happen.
std_msgs/Header header
uint32 seq                 # event counter of the world process, from 0
string kind                # contact_start, contact_end, goal_reached, agent_joined, agent_lost,
                           # run_started, run_finished, bad_command, ...
string robot               # robot the event is about, empty for run-wide events
string other               # the other party (robot name, or "obstacle"), may be empty
float64 x                  # where it happened, world frame (m)
float64 y
string detail              # free text
