"""RA-SAA(+FB) planner core, baselines, Monte Carlo evaluation and the planner node."""
