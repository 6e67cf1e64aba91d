"""RA-SAA(+FB): the paper's problem SOCP+FB, built once, solved many times.

Decision variable: a piecewise-constant feedforward ``u`` on ``n_knots`` knots.
The nominal trajectory is ``u`` rolled out with the expected model; each of N
sampled models is rolled out in closed loop with the one feedback law
``mu = sat(u + K (x_nom - x_i - noise))``. Problem::

    min   mean_i  sum_k |mu_ik|²_R dt                       (R = I / m²)
    s.t.  CVaR_alpha( sup_t C_i ) <= 0                      collision
          CVaR_alpha( sup_t d_i - seabed ) <= 0             seabed (optional)
          terminal constraint (``TerminalConfig``: ``authors`` or ``paper-squared``)
          u_min <= u <= u_max

CVaR is exact in two forms: the worst sample when ``alpha N <= 1``, one
Rockafellar–Uryasev auxiliary otherwise; ``sup_t`` is a log-sum-exp, an upper
bound of the maximum, so both smooth constraints are conservative.

After acados' model -> problem -> solver split: ``config`` (what a solve is
given: :class:`SaaConfig`, :class:`SolveRequest`), ``sampling`` (its
samples: :class:`SampleSet`, fresh or kept across replans),
``transcription`` (the symbolic problem, its variables, parameters and rows by
name), ``solvers`` (one small interface, ``solve(NlpStart) -> NlpOutput``;
IPOPT the reference), ``problem`` (:class:`SaaProblem`: pack, bound, solve,
classify) and ``result`` (:class:`PlanResult`). The formulation, the
structure that makes it fast and the solver settings are in docs/planner.md.
"""
from .config import LAZY_ROWS, MAX_SAMPLES, ROLLOUT_TOWER_BASE, SOLVERS, SaaConfig, SolveBudget, SolveRequest
from .problem import _CACHE, SaaProblem, get_problem, parameter_matrix
from .sampling import SampleDraws, SampleSet, draw_samples, draw_samples_3d
from .result import STATUS_BUDGET, STATUS_FAILED, STATUS_FEASIBLE, STATUS_INFEASIBLE, PlanResult, WarmStart
from .sqp import DenseSqp, SqpOptions, SqpResult
from .solvers import SOLVER_CLASSES, CompiledNlp, IpoptSolver, NlpOutput, NlpStart, SolverError, SqpSolver, compile_nlp
from .transcription import Layout, SaaTranscription, arrival_velocity, knot_matrix

__all__ = [
    "LAZY_ROWS", "MAX_SAMPLES", "ROLLOUT_TOWER_BASE", "SOLVERS", "SOLVER_CLASSES", "STATUS_BUDGET", "STATUS_FAILED",
    "STATUS_FEASIBLE", "STATUS_INFEASIBLE", "CompiledNlp", "IpoptSolver", "SqpSolver", "compile_nlp", "Layout", "NlpOutput", "NlpStart", "PlanResult",
    "SaaConfig", "SaaProblem", "SaaTranscription", "SampleDraws", "SampleSet", "SolveBudget", "SolveRequest", "SolverError", "DenseSqp", "SqpOptions", "SqpResult",
    "WarmStart", "_CACHE", "arrival_velocity", "draw_samples", "draw_samples_3d", "get_problem", "knot_matrix", "parameter_matrix",
]
