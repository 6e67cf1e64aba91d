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


def _planner(seed):
    from uuv_planner import methods
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import generate

    scenario = generate(seed)
    planner = Planner(scenario, SaaConfig(n_samples=10, gains=methods.get("ra-saa-fb").gains), 0.2,
                      np.random.default_rng(1))
    return planner, planner.plan(scenario.initial_state(), 0.0, warm=False)


def test_tightening_lowers_the_collision_rate_of_a_plan_built_to_fail_until_it_is_certified():
    """Scenario 34 at N = 10: the SAA's plan collides on ~10 % of fresh plants. Certification adds a
    margin to the sampled obstacles and re-solves until the bound, at beta / rounds, is below 2 %."""
    from uuv_planner.certify import CertifyConfig

    planner, result = _planner(34)
    before = planner.validate(result, np.random.default_rng(5), 2000)
    assert before.collision_bound(0.05) > 0.02  # uncertifiable as planned: the test can fail
    config = CertifyConfig(budget_s=600.0)  # rounds, not the clock, end it: the same on any machine
    kept = planner.certify(result, np.random.default_rng(6), config)
    c = kept.certification
    assert c.status == "certified" and c.certified_collision_bound <= 0.02
    assert c.margin_m > 0.0 and kept.obstacle_margin_m == c.margin_m and kept.feasible
    assert 2 <= c.rounds <= config.max_rounds and c.n_samples_used == 10
    # the bound is the Clopper-Pearson bound of that round's count, at the split confidence
    events = round(c.validation_collision_rate * config.validation_samples)
    assert c.certified_collision_bound == pytest.approx(
        clopper_pearson_upper(events, config.validation_samples, config.beta / config.max_rounds), rel=1e-12)
    after = planner.validate(kept, np.random.default_rng(5), 2000)  # the same fresh plants as before
    assert after.collision_rate < 0.5 * before.collision_rate
    assert kept.objective >= result.objective * 0.99  # the margin costs energy, it does not save it
    assert planner.last is kept and planner.obstacle_margin_m == c.margin_m  # the next replan starts there


def test_a_safe_plan_is_certified_as_it_is_in_one_round():
    from uuv_planner.certify import CertifyConfig

    planner, result = _planner(6)
    kept = planner.certify(result, np.random.default_rng(6), CertifyConfig(budget_s=600.0))
    c = kept.certification
    assert c.status == "certified" and c.rounds == 1 and c.margin_m == 0.0
    assert np.array_equal(kept.plan.u, result.plan.u)


def test_a_plan_that_cannot_be_certified_in_its_rounds_is_reported_uncertified_with_its_best_bound():
    from uuv_planner.certify import CertifyConfig

    planner, result = _planner(34)
    config = CertifyConfig(budget_s=600.0, max_rounds=1, validation_samples=400, risk_target=0.5 / 100 * 2)
    kept = planner.certify(result, np.random.default_rng(6), config)
    c = kept.certification
    assert c.status == "uncertified" and c.rounds == 1 and c.certified_collision_bound > config.risk_target
    assert kept.summary()["certification"] == "uncertified" and kept.summary()["certified_collision_bound"] > 0.01


@pytest.mark.parametrize("kw, match", [
    ({"validation_samples": 0}, "validation_samples"), ({"beta": 1.0}, "beta"), ({"risk_target": 0.0}, "risk_target"),
    ({"max_rounds": 0}, "max_rounds"), ({"first_margin_m": 0.0}, "first_margin_m"), ({"budget_s": -1.0}, "budget_s"),
    ({"validation_samples": 100}, "cannot certify"), ({"search": "golden"}, "search"), ({"step_m": 0.0}, "step_m"),
    ({"step_m": math.nan}, "step_m"), ({"step_m": 2.0}, "step_m"),
])
def test_a_certification_that_could_never_hold_is_refused(kw, match):
    from uuv_planner.certify import CertifyConfig

    with pytest.raises(ValueError, match=match):
        CertifyConfig(**kw)


def test_a_margin_carried_from_the_last_replan_comes_down_when_less_also_certifies():
    """Online the margin of the last certified plan starts the next replan. When that plan certifies
    as it is, the search brackets [0, that margin] and bisects down: a margin does not ratchet up."""
    from uuv_planner.certify import CertifyConfig

    planner, _ = _planner(34)
    planner.obstacle_margin_m = 0.6  # more than scenario 34 needs (0.1-0.2 m)
    result = planner.plan(planner.scenario.initial_state(), 0.0, warm=False)
    assert result.obstacle_margin_m == 0.6
    kept = planner.certify(result, np.random.default_rng(8), CertifyConfig(budget_s=600.0))
    c = kept.certification
    assert c.status == "certified" and c.margin_m < 0.6 and c.rounds >= 2
    assert kept.objective < result.objective  # less margin, less energy


def _spy_margins(planner) -> list:
    """The margins ``planner``'s problem is solved with from here on, in order."""
    tried, solve = [], planner.problem.solve

    def spy(request):
        tried.append(request.obstacle_margin_m)
        return solve(request)

    planner.problem.solve = spy
    return tried


def test_the_step_search_climbs_in_steps_to_the_first_margin_that_certifies():
    """Scenario 34 from no margin: each round adds ``step_m``; the kept margin certifies and the one a
    step below it did not (it was tried, in the round before)."""
    from uuv_planner.certify import CertifyConfig

    planner, result = _planner(34)
    config = CertifyConfig(budget_s=600.0, search="step", step_m=0.05)
    tried = _spy_margins(planner)
    kept = planner.certify(result, np.random.default_rng(6), config)
    c = kept.certification
    assert c.status == "certified" and c.certified_collision_bound <= 0.02 and c.margin_m > 0.0
    assert tried == pytest.approx([0.05 * k for k in range(1, len(tried) + 1)])  # up by steps, never back
    assert c.margin_m == pytest.approx(tried[-1]) and c.rounds == len(tried) + 1  # the plan's own round first


def test_the_step_search_tries_one_step_down_from_a_carried_margin_that_certifies():
    """A replan whose carried margin certifies needs two rounds: itself and one step below, kept if it
    certifies too (so a margin comes down a step a replan as the obstacle falls behind)."""
    from uuv_planner.certify import CertifyConfig

    planner, _ = _planner(34)
    planner.obstacle_margin_m = 0.6  # more than scenario 34 needs (0.1-0.2 m)
    result = planner.plan(planner.scenario.initial_state(), 0.0, warm=False)
    tried = _spy_margins(planner)
    kept = planner.certify(result, np.random.default_rng(8), CertifyConfig(budget_s=600.0, search="step"))
    c = kept.certification
    assert tried == pytest.approx([0.55]) and c.rounds == 2
    assert c.status == "certified" and c.margin_m == pytest.approx(0.55) and kept.objective < result.objective


def test_a_margin_that_leaves_no_plan_is_a_ceiling_and_the_search_looks_below_it():
    """The authors' location 9 (file entry 8) at eps 0.5: the start lies 0.87 m from the obstacle. While
    no plan certifies, the margin doubles until one leaves no feasible plan; the search then bisects
    between the last feasible margin and that ceiling instead of stopping there."""
    from uuv_planner import methods
    from uuv_planner.certify import CertifyConfig
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import Scenario

    scenario = Scenario((-2.0371734766628222, 2.1450755291088677, -0.2632131651732976),
                        (-2.5223858487908526, 5.424443930345709, -2.5223858487908526), 12.0,
                        ((0.07095307542210483, 3.9372258193245475, 1.8928282058897108),))
    planner = Planner(scenario, SaaConfig(gains=methods.get("ra-saa-fb").gains), 0.5, np.random.default_rng(5))
    result = planner.plan(scenario.initial_state(), 0.0, warm=False)
    assert result.feasible, result.reason
    tried = []
    solve = planner.problem.solve

    def spy(request):
        out = solve(request)
        tried.append((request.obstacle_margin_m, out.feasible))
        return out

    planner.problem.solve = spy
    kept = planner.certify(result, np.random.default_rng(9), CertifyConfig(budget_s=600.0))
    ceiling = next(i for i, (_m, feasible) in enumerate(tried) if not feasible)
    assert ceiling >= 1 and all(feasible for _m, feasible in tried[:ceiling])  # climbed while none certified
    after = [m for m, _f in tried[ceiling + 1:]]
    assert after and all(tried[ceiling - 1][0] < m < tried[ceiling][0] for m in after[:1])  # looked below it
    assert kept.certification.margin_m < tried[ceiling][0]


def test_a_plan_handed_to_the_tracker_flies_on_the_campaigns_plants_as_the_method_flies_its_own():
    # certify_check.py's independent check flies a kept plan this way: it must be the campaign's flight
    from uuv_planner import methods
    from uuv_planner.baselines.ra_saa import RaSaa
    from uuv_planner.evaluation.campaign import _streams, cell_plants, fly, run_cell, scenario_at
    from uuv_sim.metrics import clearance_m
    from uuv_sim.uncertainty import NoiseConfig

    scenario, eps, n = scenario_at(3), 0.2, 3
    cell = run_cell("ra-saa-fb", eps, 3, models=n)
    plant_rng, _, _, ctrl_rng = _streams(0, 3, eps)
    plants = cell_plants(plant_rng, n, eps, scenario)
    method = methods.make_controller("ra-saa-fb", eps)
    method.reset(scenario, n, ctrl_rng)
    tracker = RaSaa(methods.get("ra-saa-fb").gains, eps)
    tracker.track(method.result, scenario)
    steps = scenario.steps(0.05)
    flown = [fly(c, scenario, plants, NoiseConfig(), _streams(0, 3, eps)[1], _streams(0, 3, eps)[2], steps)
             for c in (method, tracker)]
    np.testing.assert_array_equal(flown[0], flown[1])
    np.testing.assert_allclose([clearance_m(flown[1][j], plants.obstacles[j]).min() for j in range(n)],
                               cell["min_clearance_m"], rtol=1e-12)
    assert np.ptp(flown[1][:, :, 0]) > 0.1  # it went somewhere: the comparison is not of two rests
