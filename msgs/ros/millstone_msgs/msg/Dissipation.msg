# Energy dissipation over a rolling window of simulated time, (step_start, step_end].
# header.stamp is the simulated time at step_end. Per-collision values count the
# collisions that ended inside the window; channel powers come from the energy ledger.
std_msgs/Header header
uint64 step_start
uint64 step_end
# Simulated time at step_start [s] and window length [s].
float64 time_start
float64 window
# Collisions that ended in the window, ball-ball and ball-wall.
uint64 collisions_ball_ball
uint64 collisions_ball_wall
# Mean normal / tangential damping energy per collision, E_n and E_t [J].
float64 mean_e_n
float64 mean_e_t
# Normal / tangential damping power of the ended collisions [W].
float64 p_n
float64 p_t
# Collisions per second, all kinds [1/s].
float64 collision_frequency
# Mean drive power F.v_jar [W].
float64 drive_power
# Ledger power by channel, ball-ball + ball-wall [W].
float64 p_normal_damping
float64 p_tangential_damping
float64 p_sliding
float64 p_rolling
float64 p_cohesion
float64 p_drag
# Sum of all dissipation channels [W].
float64 p_dissipated
# Granular temperature of the balls relative to the jar, window mean [m^2/s^2].
float64 granular_temperature
# Jar speed at step_end and its setpoint [rpm].
float64 rpm
float64 rpm_setpoint
