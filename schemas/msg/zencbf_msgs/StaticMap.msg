# The static scene of a run: obstacles, robots and goals. Published latched on <prefix>/world/map.
std_msgs/Header header
string scenario            # scenario name
string scenario_toml       # the whole scenario file
float64[] segments         # every obstacle edge (incl. polygon edges), x0,y0,x1,y1 flattened (m)
float64[] circles          # circular obstacles, cx,cy,r flattened (m)
uint32[] polygon_sizes     # number of vertices of each polygon obstacle
float64[] polygon_points   # the polygons' vertices, x,y flattened, polygon after polygon (m)
string[] robot_names
float64[] robot_goals      # goal of each robot, x,y flattened, in robot_names order (m)
float64 robot_radius       # (m)
