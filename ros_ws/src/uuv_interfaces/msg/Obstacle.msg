# One obstacle: a disc in the planar model's x-z plane (a sphere in the 3D view), frame "world".

float64 x_m  # centre, along the track [m] (world x)
float64 depth_m  # centre, below the mean surface [m] (world z = -depth_m)
float64 radius_m  # radius [m], > 0
