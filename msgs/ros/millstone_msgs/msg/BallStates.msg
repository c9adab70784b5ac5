# The state of every ball at one step of the millstone kernel. SI units, lab frame
# (the frame named in header.frame_id). header.stamp is the simulated time.
std_msgs/Header header
# Steps the kernel had done.
uint64 step
# Ball radius [m].
float64[] radius
# Ball centre [m].
geometry_msgs/Point[] position
# Ball velocity [m/s].
geometry_msgs/Vector3[] velocity
# Ball angular velocity [rad/s].
geometry_msgs/Vector3[] angular_velocity
