import os
import sys

import numpy as np
import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")
# the launcher honours ROS_DOMAIN_ID: a value from the shell would put parallel tests in one domain;
# tests that need a domain take one of their own (isolated_domain)
os.environ.pop("ROS_DOMAIN_ID", None)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def isolated_domain(monkeypatch):
    """A ROS domain no other test uses at the same time (every test of the graph modules: their ``pytestmark``)."""
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        yield int(domain)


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


# -- a full run records its outcomes per attack class (tests/reliability.py), in a temporary file ---------------
_OUTCOMES: dict[str, str] = {}


def pytest_runtest_logreport(report):
    """Each test's outcome, on the controller too under xdist (workers forward their reports)."""
    if report.failed:
        _OUTCOMES[report.nodeid] = "failed"
    elif report.when == "call" or report.skipped:
        _OUTCOMES.setdefault(report.nodeid, "skipped" if report.skipped else "passed")


def pytest_sessionfinish(session, exitstatus):
    if hasattr(session.config, "workerinput") or os.environ.get("UUV_MUTATION") == "1":
        return  # an xdist worker (the controller writes), or a mutant's run (judged, not reported)
    import reliability

    if reliability.complete(_OUTCOMES):
        path = reliability.write_record(_OUTCOMES)
        print(f"\nreliability record of this run: {path} (tools/make_docs.py --reliability-record {path})",
              file=sys.stderr)
