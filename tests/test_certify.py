"""The Clopper–Pearson bound against its definition, its closed form at zero events, and its coverage."""
import math

import numpy as np
import pytest
from scipy import stats

from uuv_planner.certify import clopper_pearson_upper


@pytest.mark.parametrize("events, n", [(0, 10), (1, 10), (3, 50), (34, 1000), (40, 2000), (9, 10)])
@pytest.mark.parametrize("beta", [0.05, 0.01, 0.2])
def test_the_bound_is_the_probability_at_which_so_few_events_have_chance_beta(events, n, beta):
    """The definition: ``P(Binomial(n, p_u) <= events) = beta``, and the scipy Beta quantile it is computed as."""
    p_u = clopper_pearson_upper(events, n, beta)
    assert events / n < p_u < 1.0
    assert stats.binom.cdf(events, n, p_u) == pytest.approx(beta, rel=1e-6)
    assert p_u == pytest.approx(stats.beta.ppf(1.0 - beta, events + 1, n - events), rel=1e-12)


def test_zero_events_have_the_closed_form_and_all_events_bound_nothing():
    for n in (1, 10, 2000):
        assert clopper_pearson_upper(0, n, 0.05) == pytest.approx(1.0 - 0.05 ** (1.0 / n), rel=1e-9)
        assert clopper_pearson_upper(n, n, 0.05) == 1.0
    assert clopper_pearson_upper(0, 2000, 0.05) == pytest.approx(3.0 / 2000, rel=0.01)  # the rule of three


def test_the_bound_shrinks_with_more_samples_and_grows_with_confidence():
    assert clopper_pearson_upper(2, 100, 0.05) > clopper_pearson_upper(20, 1000, 0.05) > clopper_pearson_upper(
        200, 10000, 0.05) > 0.02
    assert clopper_pearson_upper(20, 1000, 0.01) > clopper_pearson_upper(20, 1000, 0.05) > clopper_pearson_upper(
        20, 1000, 0.2)


@pytest.mark.parametrize("p", [0.005, 0.02, 0.1])
def test_the_bound_covers_the_true_probability_at_least_one_minus_beta_of_the_time(p):
    rng = np.random.default_rng(7)
    n, beta, draws = 2000, 0.05, 4000
    covered = sum(p <= clopper_pearson_upper(int(k), n, beta) for k in rng.binomial(n, p, draws))
    low = 1.0 - beta - 3.0 * math.sqrt(beta * (1.0 - beta) / draws)  # three standard errors of the estimate
    assert covered / draws >= low


@pytest.mark.parametrize("events, n, beta", [(-1, 10, 0.05), (11, 10, 0.05), (0, 0, 0.05), (1.0, 10, 0.05),
                                             (True, 10, 0.05), (1, 10, 0.0), (1, 10, 1.0), (1, 10, math.nan)])
def test_a_count_or_confidence_that_is_not_one_is_refused(events, n, beta):
    with pytest.raises(ValueError):
        clopper_pearson_upper(events, n, beta)


def test_a_validation_reports_its_collision_count_and_the_bound_it_certifies():
    from uuv_planner import methods
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import generate

    scenario = generate(17)
    planner = Planner(scenario, SaaConfig(n_samples=10, gains=methods.get("ra-saa-fb").gains), 0.2,
                      np.random.default_rng(1))
    result = planner.plan(scenario.initial_state(), 0.0, warm=False)
    validation = planner.validate(result, np.random.default_rng(1001), 400)
    assert validation.collisions == round(validation.collision_rate * 400)
    assert validation.collision_bound(0.05) == clopper_pearson_upper(validation.collisions, 400, 0.05)
    assert validation.collision_bound(0.05) > validation.collision_rate
