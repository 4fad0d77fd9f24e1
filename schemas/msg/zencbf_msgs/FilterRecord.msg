# What one robot's safety filter saw and answered in one step.
# header.stamp is the stamp of the observation (scan/pose) this step answers;
# header.frame_id is the robot name.
std_msgs/Header header
uint32 seq                 # step counter of this robot's filter, from 0
string variant             # filter variant, e.g. "ce-cbf"
float64 h                  # safety value at the look-ahead point (1.0 when nothing is detected)
float64[2] grad_h          # gradient of h, world frame (zeros when nothing is detected)
float64 k_cir              # circulation coefficient
float64 k_sts              # its mapped bound
bool hold                  # circulation hold flag after the step
float64[2] u_nom           # nominal single-integrator input, world frame (m/s)
float64[2] u               # rectified single-integrator input, world frame (m/s)
float64 v                  # unicycle forward speed sent (m/s)
float64 omega              # unicycle turn rate sent (rad/s)
uint32 n_points            # number of LiDAR points the filter kept
float32[] points           # the kept points, x0,y0,x1,y1,... world frame (m)
string status              # solver status, e.g. "solved"
string reason              # why the step fell back or held, empty when normal
float64 solve_time_us      # wall time of the QP solve (microseconds)
string mode                # the controller's mode after the step, e.g. "hold"; empty when it reports none
int8 sense                 # circulation sense in use: +1 = theta_cir +pi/2, -1 = -pi/2, 0 = not reported
string event               # what changed the mode in this step, e.g. "stall+hold"; empty when nothing did
