"""Compile the planner's CasADi NLPs, and the functions that read their solutions, to C once and reuse them.

One shared object per problem structure holds what IPOPT calls (``nlp_f``, ``nlp_g``,
``nlp_grad_f``, ``nlp_jac_g``), the problem's own ``nlp`` and its readers (``terms``,
``report``): one C file, so the rollouts the readers share with the NLP are generated and
compiled once, and one gcc run per structure instead of three. IPOPT loads it directly —
3.6x faster than CasADi's virtual machine on these rollouts (cold N = 10 solve: 0.36 s
against 1.63 s, scripts/bench.py). The cache (content-addressed, atomic, ``$UUV_CACHE_DIR``,
``UUV_COMPILE=0`` to turn it off) is :mod:`uuv_sim.codegen`'s.
"""
from __future__ import annotations

from uuv_sim.codegen import build_shared, compile_enabled

# CasADi builds the gradient of the Lagrangian w.r.t. x and every parameter (29 475 at N = 10 over
# 200 steps) for ``lam_p``, and generates it into every structure's C; IPOPT never calls it (0 calls
# per solve) and nothing here reads ``lam_p``
NLPSOL_OPTIONS = {"calc_lam_p": False, "no_nlp_grad": True}


def compiled_nlp(solver, oracle, readers=(), name: str = "nlp") -> str | None:
    """Path of the shared object of ``solver``'s functions, its ``oracle`` (named ``nlp``) and the
    ``readers`` (each loadable by its own name with ``casadi.external``), built on first use;
    ``None`` when compiling is off or fails."""
    import casadi as ca

    if not compile_enabled():
        return None
    gen = ca.CodeGenerator(f"{name}.c")
    for function in [oracle, *(solver.get_function(f) for f in solver.get_function()), *readers]:
        gen.add(function)
    return build_shared(gen.dump().encode(), name)

