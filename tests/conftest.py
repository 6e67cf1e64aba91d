import os

import numpy as np
import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True)
def _trace_the_plant_afresh_in_mutation_runs():
    """Mutation runs (tools/mutation.sh): every test re-traces the compiled plant step.

    The single plant caches its traced CasADi function per process; mutmut maps
    a mutant to the tests that call the mutated function, and a test served
    from that cache would never be mapped to the code it depends on.
    """
    if os.environ.get("UUV_MUTATION") == "1":
        from uuv_sim.plant import _native_substeps

        _native_substeps.cache_clear()
    yield
