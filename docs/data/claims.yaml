# The paper's claims about its Monte Carlo results (§4.3, "Results"), one entry each, with the
# sentence it comes from. tools/claims.py reads each against a four-method campaign's per-plant
# results, paired by location; tools/make_docs.py renders the committed campaign's verdicts in
# docs/reproduction.md ("Claims, one by one").
#
# check.kind:
#   lower       method's mean is below each of `than`'s at every eps listed (paired, one-sided)
#   not-higher  method's mean is not significantly above any of `than`'s at any eps listed
#   similar     method and `than` do not differ significantly at any eps listed (paired, two-sided)
#   grows       each method's location means are higher at the largest eps than at the smallest
#   flat        each method's location means are not significantly higher at the largest eps
# eps: the levels the sentence speaks of; `all`: every level of the campaign.
# metric: a per-plant column of results.csv (final_error_m, collision, energy_ns, energy_n2s).
claims:
  - id: ra-saa-similar-at-small-eps
    figure: final position error
    sentence: "we observe that the original RA-SAA and RA-SAA+FB performance is similar for small uncertainties"
    check: {kind: similar, method: [ra-saa], than: [ra-saa-fb], metric: final_error_m, eps: [0.01, 0.02]}
  - id: ra-saa-error-grows
    figure: final position error
    sentence: "as uncertainty grows, the original RA-SAA's final position error increases due to infeasibility"
    check: {kind: grows, method: [ra-saa], metric: final_error_m}
  - id: mppi-error-grows
    figure: final position error
    sentence: "while MPPI's performance also deteriorates"
    check: {kind: grows, method: [mppi], metric: final_error_m}
  - id: fb-error-below-astar
    figure: final position error
    sentence: "For ε = {0.2, 0.5}, the final position error of RA-SAA+FB is slightly smaller than that of A*+PID+CBF"
    check: {kind: lower, method: [ra-saa-fb], than: [astar-pid-cbf], metric: final_error_m, eps: [0.2, 0.5]}
  - id: ra-saa-mppi-collisions-grow
    figure: collision rate
    sentence: "both RA-SAA and MPPI are sensitive to increased uncertainty"
    check: {kind: grows, method: [ra-saa, mppi], metric: collision}
  - id: fb-collisions-robust
    figure: collision rate
    sentence: "RA-SAA+FB, on the other hand, is robust to parameter uncertainty"
    check: {kind: flat, method: [ra-saa-fb], metric: collision}
  - id: astar-collisions-grow
    figure: collision rate
    sentence: "We also observe a slight increase in the collision rate for A*+PID+CBF"
    check: {kind: grows, method: [astar-pid-cbf], metric: collision}
  - id: fb-collisions-below-astar-at-0.5
    figure: collision rate
    sentence: "At ε=0.5, the collision rate of RA-SAA+FB is significantly lower than that of A*+PID+CBF"
    check: {kind: lower, method: [ra-saa-fb], than: [astar-pid-cbf], metric: collision, eps: [0.5]}
  - id: fb-least-energy
    figure: energy consumption (N² s)
    sentence: "In all cases, RA-SAA+FB consumes the same or less input energy than other methods"
    check: {kind: not-higher, method: [ra-saa-fb], than: [ra-saa, astar-pid-cbf, mppi], metric: energy_n2s, eps: all}
