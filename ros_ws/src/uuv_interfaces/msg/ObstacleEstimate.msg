# The obstacle estimate in force from its stamp until next_update_s: each obstacle's estimated
# centre and size, and the uncertainty the planner samples around them (docs/design.md, "Obstacles").

std_msgs/Header header  # stamp = when the estimate was made [sim time]; frame_id "world"

uuv_interfaces/Obstacle[] obstacles  # at least one
float64 position_halfwidth_m  # each true centre lies within +- this of the estimate, per axis [m], >= 0
float64 size_rel  # each true radius lies within +- this share of the estimate [-], in [0, 1)
float64 next_update_s  # when the next estimate comes [s, sim time]; +inf: none is scheduled
