# One replan tick's answer: the lockstep handshake between planner, feedback and simulator
# (docs/graph.md, "Lockstep"), with the figures of the solve behind it. Times are sim time.
# NaN means "none" where a field says so.

std_msgs/Header header  # stamp = the tick answered; frame_id unused

float64 tick_s  # the tick answered [s]
float64 next_tick_s  # the next tick the planner will answer [s]; NaN: none (the mission ends)
float64 plan_t0_s  # t0 of the plan published for this tick [s]; NaN: no plan published
float64 solve_time_s  # wall time of the solve [s]; NaN: no solve
uint32 iterations  # solver iterations of the solve; 0: no solve
float64 cvar_m  # the plan's CVaR of the collision constraint [m] (<= 0: satisfied); NaN: no solve
float64 terminal_mean_sq_error_m2  # mean over samples of the squared terminal error [m^2]; NaN: no solve
string status  # the solve's outcome: feasible, budget (stopped by its wall budget, constraints met), infeasible, failed, ...; empty: no solve
string reason  # why, in words, when the outcome is not feasible (the planner's status says the same)
bool feasible  # the solve met its constraints (status feasible or budget)
float64 certified_collision_bound  # the plan's certified P(collision) upper bound [-]; NaN: not certified
