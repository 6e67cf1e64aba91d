"""The docs/design.md §4 metrics and the campaign's statistics against values computed by hand."""
import json
import math

import numpy as np
import pytest
from scipy import stats

from uuv_planner.evaluation import campaign
from uuv_planner.evaluation.campaign import CampaignConfig, aggregate, cell_file, run_cell
from uuv_sim.metrics import clearance_m, energy_n2s, energy_ns, final_error_m, run_metrics, signed_clearance
from uuv_planner.evaluation.stats import (
    clopper_pearson, clustered_rate_interval, holm, mean_interval, one_sided_ttest, paired_difference, summary_rows,
    welch_t, wilcoxon_signed_rank,
)
from uuv_sim.model import ModelParams, rest_state

P = ModelParams()


def uuv_at(points, vessel_x=None):
    """States at rest with the UUV at each ``(x, d)`` (vessel above it unless given)."""
    return np.array([rest_state((x, d, x if vessel_x is None else vessel_x)) for x, d in points])


# -- metrics -------------------------------------------------------------------------------------------------
def test_energy_of_a_known_force_history():
    times = np.array([0.0, 0.5, 1.0, 2.0])  # uneven steps: dt matters
    states = uuv_at([(0.0, 3.0)] * 4)
    states[:, 8:12] = [[3.0, 4.0, 0.0, 0.0], [0.0, 0.0, 10.0, 0.0], [0.0, 0.0, 0.0, 2.0], [99.0, 99.0, 99.0, 99.0]]
    # left Riemann sum: |f_k|² held over [t_k, t_k+1); the last sample closes the interval
    expected = 25.0 * 0.5 + 100.0 * 0.5 + 4.0 * 1.0
    assert energy_n2s(times, states) == pytest.approx(expected, rel=1e-15)


def test_energy_of_the_gravity_trim_held_for_ten_seconds():
    times = np.linspace(0.0, 10.0, 201)
    states = uuv_at([(0.0, 3.0)] * 201)
    assert energy_n2s(times, states) == pytest.approx((P.m_bar * P.g) ** 2 * 10.0, rel=1e-12)


def test_clearance_and_collision_of_a_path_crossing_a_circle():
    obstacle = np.array([[0.0, 3.0, 1.0]])
    xs = np.linspace(-3.0, 3.0, 61)
    through = uuv_at([(x, 3.0) for x in xs])  # straight through the centre
    c = clearance_m(through, obstacle)
    assert np.allclose(c, np.abs(xs) - 1.0, atol=1e-12)
    m = run_metrics(np.arange(61) * 0.1, through, (3.0, 3.0, 3.0), obstacle)
    assert m.min_clearance_m == pytest.approx(-1.0, abs=1e-12) and m.collision
    passing = uuv_at([(x, 4.5) for x in xs])  # 0.5 m below the circle's bottom
    m = run_metrics(np.arange(61) * 0.1, passing, (3.0, 4.5, 3.0), obstacle)
    assert m.min_clearance_m == pytest.approx(0.5, abs=1e-12) and not m.collision
    # the nearest of several obstacles counts, and the paper's C is minus the clearance
    two = np.array([[0.0, 3.0, 1.0], [2.0, 4.5, 0.3]])
    assert clearance_m(passing, two)[xs.tolist().index(2.0)] == pytest.approx(-0.3, abs=1e-12)
    assert np.allclose(signed_clearance(np.array([[0.0, 4.5]]), two), -0.5)


def test_final_error_and_the_cut_at_t_f():
    times = np.arange(0.0, 3.01, 0.5)
    states = uuv_at([(0.0, 3.0), (0.5, 3.0), (1.0, 3.0), (1.5, 3.0), (2.0, 3.0), (-2.0, 3.0), (-2.0, 3.0)])
    # at t_f = 1 s the UUV is at (1, 3) with the vessel above it (X = 1): error (3, -4, 0), 5 m
    target = (4.0, -1.0, 1.0)
    assert final_error_m(states[:3], target) == pytest.approx(5.0, rel=1e-12)
    obstacle = np.array([[-2.0, 3.0, 0.2]])  # the path ends inside it, after t_f
    cut = run_metrics(times, states, target, obstacle, t_f_s=1.0)
    assert cut.final_error_m == pytest.approx(5.0, rel=1e-12)
    assert cut.duration_s == 1.0 and not cut.collision
    assert cut.min_clearance_m == pytest.approx(1.8, abs=1e-12)  # the start, 2 m from the centre
    whole = run_metrics(times, states, target, obstacle)
    assert whole.collision and whole.duration_s == 3.0
    assert cut.energy_n2s == pytest.approx(energy_n2s(times[:3], states[:3]))
    with pytest.raises(ValueError, match="two states"):
        run_metrics(times, states, target, obstacle, t_f_s=0.2)


# -- statistics ------------------------------------------------------------------------------------------------
CONFIG = CampaignConfig(locations=6, models=4, eps=(0.2,), methods=("ra-saa-fb", "mppi"))


def write_cells(out, values):
    """``values[method]``: ``(locations, models)`` final errors; energy and collision follow from them."""
    for method, table in values.items():
        for loc, row in enumerate(table):
            cell = {**CONFIG.cell_key(method, 0.2, loc),
                    "final_error_m": list(row), "collision": [bool(v > 1.0) for v in row],
                    "energy_n2s": [1e6 * v for v in row], "energy_ns": [1e3 * v for v in row], "min_clearance_m": [1.0 - v for v in row],
                    "offline_time_s": 0.1, "online_time_s": 0.2}
            path = cell_file(out, CONFIG, method, 0.2, loc)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(cell))


def test_aggregate_is_per_location_means_then_a_one_sided_ttest(tmp_path, rng):
    ours = rng.uniform(0.3, 0.6, size=(6, 4))
    theirs = rng.uniform(0.3, 0.9, size=(6, 4)) + np.linspace(0.0, 0.5, 6)[:, None]
    theirs[2, 0] = 1.6  # one plant dominates its location (pooling per plant would weigh it differently)
    write_cells(tmp_path, {"ra-saa-fb": ours, "mppi": theirs})
    summary = aggregate(CONFIG, tmp_path)
    rows = {r["method"]: r for r in summary["rows"]}
    per_loc_ours, per_loc_theirs = ours.mean(axis=1), theirs.mean(axis=1)
    for name, per_loc in (("ra-saa-fb", per_loc_ours), ("mppi", per_loc_theirs)):
        assert rows[name]["final_error_m_mean"] == pytest.approx(per_loc.mean(), rel=1e-12)
        assert rows[name]["final_error_m_std"] == pytest.approx(np.std(per_loc, ddof=1), rel=1e-12)
    expected = stats.ttest_ind(per_loc_ours, per_loc_theirs, equal_var=True, alternative="less").pvalue
    assert rows["mppi"]["final_error_m_p"] == pytest.approx(expected, rel=1e-12)
    assert rows["mppi"]["final_error_m_significant"] == (expected < 0.05)
    # these are different numbers: the test tells the right statistic from its look-alikes
    pooled = stats.ttest_ind(ours.ravel(), theirs.ravel(), alternative="less").pvalue
    two_sided = stats.ttest_ind(per_loc_ours, per_loc_theirs).pvalue
    swapped = stats.ttest_ind(per_loc_theirs, per_loc_ours, alternative="less").pvalue
    for wrong in (pooled, two_sided, swapped):
        assert abs(wrong - expected) > 1e-3 * expected
    assert abs(np.std(per_loc_ours) - np.std(per_loc_ours, ddof=1)) > 1e-3
    # collision rate per location is the fraction of its plants
    assert rows["mppi"]["collision_mean"] == pytest.approx(np.mean((theirs > 1.0).mean(axis=1)))
    assert "final_error_m_p" not in rows["ra-saa-fb"]
    lines = (tmp_path / "results.csv").read_text().strip().splitlines()
    assert len(lines) == 1 + 2 * 6 * 4


def test_the_reference_clearly_lower_is_significant_and_clearly_higher_is_not(tmp_path, rng):
    base = rng.uniform(0.4, 0.6, size=(6, 4))
    write_cells(tmp_path / "lower", {"ra-saa-fb": base, "mppi": base + 0.5})
    write_cells(tmp_path / "higher", {"ra-saa-fb": base + 0.5, "mppi": base})
    lower = {r["method"]: r for r in aggregate(CONFIG, tmp_path / "lower")["rows"]}["mppi"]
    higher = {r["method"]: r for r in aggregate(CONFIG, tmp_path / "higher")["rows"]}["mppi"]
    assert lower["final_error_m_significant"] and lower["final_error_m_p"] < 1e-6
    assert not higher["final_error_m_significant"] and higher["final_error_m_p"] > 1 - 1e-6


# -- fairness ------------------------------------------------------------------------------------------------
class RecordingController:
    """A deterministic controller that records everything it is shown."""

    offline_time_s = 0.0
    online_time_s = 0.0

    def __init__(self, log):
        self.log = log

    def reset(self, scenario, n, rng):
        self.log.append(("reset", scenario, n, rng.random()))
        self.hold = None

    def command(self, k, t, x):
        if self.hold is None:
            self.hold = x.copy()
        self.log.append(("measured", k, x.copy()))
        u = np.tile(P.gravity_trim(), (x.shape[0], 1))
        u[:, 1] += 800.0 * (self.hold[:, 1] - x[:, 1])  # a little PD on r: keeps the plants bounded
        return u


def test_every_method_meets_the_same_plants_and_noise(monkeypatch):
    logs = {}

    def factory(method, eps, profile="project"):
        logs[method] = []
        return RecordingController(logs[method])

    monkeypatch.setattr("uuv_planner.methods.make_controller", factory)
    cells = {m: run_cell(m, 0.2, 3, models=3) for m in ("ra-saa-fb", "mppi")}
    a, b = logs["ra-saa-fb"], logs["mppi"]
    assert len(a) == len(b) > 100
    assert a[0][1] == b[0][1] and a[0][3] == b[0][3]  # same scenario, same controller stream
    for (_, ka, xa), (_, kb, xb) in zip(a[1:], b[1:]):
        assert ka == kb and np.array_equal(xa, xb)  # same plants, process and sensing noise
    for metric in ("final_error_m", "energy_n2s", "min_clearance_m"):
        assert cells["ra-saa-fb"][metric] == cells["mppi"][metric]
    # and the streams are real: another location, or another eps, meets other plants
    logs.clear()
    run_cell("ra-saa-fb", 0.2, 4, models=3)
    other_location = logs["ra-saa-fb"]
    logs.clear()
    run_cell("ra-saa-fb", 0.5, 3, models=3)
    other_eps = logs["ra-saa-fb"]
    assert not np.array_equal(other_location[5][2], a[5][2])
    assert not np.array_equal(other_eps[5][2], a[5][2])
    # sensing noise is on: what the controllers saw is not the plant's rest start
    start = a[1][2]
    assert np.std(start[:, :8] - start[:, :8].mean(axis=0)) > 0.0


def test_plant_streams_are_keyed_by_seed_location_and_eps():
    draw = lambda *key: [g.random() for g in campaign._streams(*key)]  # noqa: E731
    assert draw(0, 3, 0.2) == draw(0, 3, 0.2)
    for other in ((1, 3, 0.2), (0, 4, 0.2), (0, 3, 0.05)):
        assert draw(*other) != draw(0, 3, 0.2)
    first = draw(0, 3, 0.2)
    assert len(set(first)) == len(first)  # one independent stream per purpose
    assert all(math.isfinite(v) for v in first)


@pytest.mark.parametrize("shift", [0.0, 0.3, 1.0, -0.5])
def test_one_sided_ttest_agrees_with_scipy(rng, shift):
    a = rng.normal(size=30)
    b = rng.normal(loc=shift, size=25)
    expected = stats.ttest_ind(a, b, equal_var=True, alternative="less").pvalue
    assert one_sided_ttest(a, b) == pytest.approx(expected, rel=1e-12)
    # direction: a clearly lower is significant, clearly higher is not
    assert one_sided_ttest(a - 5, b) < 0.05 < one_sided_ttest(a + 5, b)
    # degenerate: both constant (e.g. no collisions anywhere)
    assert one_sided_ttest(np.zeros(5), np.zeros(5)) == 1.0
    assert one_sided_ttest(np.zeros(5), np.ones(5)) == 0.0


def test_a_paired_difference_is_students_interval_on_the_differences_and_sees_what_the_spread_hides(rng):
    """The mean of ours - other, mean ± t_(0.975, n-1) s / sqrt(n), and p = 2 P(T > |t|), written out;
    a 0.5 % shift under a 30 % spread over locations is plain when paired and lost unpaired."""
    locations = 6000.0 * (1.0 + 0.3 * rng.normal(size=40))
    other = locations + rng.normal(scale=5.0, size=40)
    ours = other * 1.005 + rng.normal(scale=5.0, size=40)
    d = ours - other
    half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
    t = d.mean() / (d.std(ddof=1) / math.sqrt(d.size))
    got = paired_difference(ours, other)
    assert got["mean"] == pytest.approx(d.mean(), rel=1e-12) and got["pairs"] == 40
    assert (got["low"], got["high"]) == pytest.approx((d.mean() - half, d.mean() + half), rel=1e-10)
    assert got["p"] == pytest.approx(2 * stats.t.sf(abs(t), d.size - 1), rel=1e-9)
    assert got["low"] > 0 and got["p"] < 1e-6 < 0.05 < one_sided_ttest(other, ours)
    assert paired_difference([1.0, 2.0, 3.0], [0.5, 1.5, 2.5]) == {"mean": 0.5, "low": 0.5, "high": 0.5, "p": 0.0,
                                                                  "pairs": 3}
    assert paired_difference([1.0, 2.0], [1.0, 2.0])["p"] == 1.0
    # one-sided: half the two-sided p in the direction of the difference, its complement against it
    assert paired_difference(ours, other, alternative="greater")["p"] == pytest.approx(stats.t.sf(t, d.size - 1))
    assert paired_difference(ours, other, alternative="less")["p"] == pytest.approx(stats.t.cdf(t, d.size - 1))
    assert paired_difference(ours, other, alternative="less")["low"] == got["low"]  # the interval stays two-sided
    assert paired_difference([1.0, 2.0, 3.0], [0.5, 1.5, 2.5], alternative="less")["p"] == 1.0
    assert math.isnan(paired_difference([1.0], [0.0])["p"])
    for bad in (([1.0, math.nan], [0.0, 0.0]), ([], []), ([1.0, 2.0], [1.0])):
        with pytest.raises(ValueError):
            paired_difference(*bad)


def test_one_sided_ttest_edges():
    assert math.isnan(one_sided_ttest([1.0], [1.0, 2.0])) and math.isnan(one_sided_ttest([1.0, 2.0], [3.0]))
    assert one_sided_ttest([1.0, 2.0], [3.0, 4.0]) == pytest.approx(0.0527864045, rel=1e-9)  # two each is enough
    assert one_sided_ttest([2.0, 2.0], [2.0, 2.0]) == 1.0  # equal constants: not lower
    # one constant sample, the other not: scipy's test, not the shortcut
    for ours, other in (([0.0, 0.0, 0.0], [1.0, 2.0, 3.0]), ([0.0, 1.0, 0.0, 1.0], [5.0, 5.0, 5.0, 5.0]),
                        ([5.0, 5.0, 5.0], [0.0, 1.0, 2.0])):
        expected = stats.ttest_ind(ours, other, alternative="less").pvalue
        assert one_sided_ttest(ours, other) == pytest.approx(expected, rel=1e-12)
    assert one_sided_ttest([0.0, 1.0], [1.0, 2.0]) == pytest.approx(
        stats.ttest_ind([0, 1], [1, 2], alternative="less").pvalue)


def test_mean_interval_is_students_and_covers_a_normal_mean_in_93_to_97_percent_of_2000_draws():
    v = np.array([0.31, 0.29, 0.35, 0.30, 0.28, 0.33])
    ci = mean_interval(v, 0.95)
    low, high = stats.t.interval(0.95, v.size - 1, loc=v.mean(), scale=stats.sem(v))
    assert (ci.estimate, ci.low, ci.high, ci.n) == (pytest.approx(v.mean()), pytest.approx(low), pytest.approx(high), 6)
    assert math.isnan(mean_interval([1.0]).low) and mean_interval([2.0, 2.0]).low == mean_interval([2.0, 2.0]).high == 2.0
    # coverage: 2000 samples of 20 normal values around a known mean
    draws = np.random.default_rng(2026).normal(0.3, 0.05, size=(2000, 20))
    covered = [(c.low <= 0.3 <= c.high) for c in map(mean_interval, draws)]
    assert 0.93 <= np.mean(covered) <= 0.97
    with pytest.raises(ValueError, match="confidence"):
        mean_interval(v, 1.0)
    with pytest.raises(ValueError, match="finite"):
        mean_interval([1.0, np.nan])


def test_clopper_pearson_is_the_beta_quantiles_and_covers_at_least_its_confidence():
    for k, n in ((0, 2000), (14, 2000), (2000, 2000), (3, 7)):
        ci = clopper_pearson(k, n, 0.95)
        low = 0.0 if k == 0 else stats.beta.ppf(0.025, k, n - k + 1)
        high = 1.0 if k == n else stats.beta.ppf(0.975, k + 1, n - k)
        assert ci.low == pytest.approx(low, abs=1e-12) and ci.high == pytest.approx(high, abs=1e-12)
        assert ci.estimate == k / n and ci.n == n
    # the one-sided bound certification uses is this interval's upper end at twice the tail
    from uuv_planner.certify import clopper_pearson_upper

    assert clopper_pearson(14, 2000, 0.90).high == pytest.approx(clopper_pearson_upper(14, 2000, 0.05), rel=1e-9)
    # exact coverage at a campaign's rate and size: the binomial probability of the k whose interval holds p
    p, n = 0.01, 2000
    intervals = [clopper_pearson(j, n) for j in range(80)]  # P(k >= 80) < 1e-20 at this rate
    holds = np.array([ci.low <= p <= ci.high for ci in intervals])
    assert stats.binom.pmf(np.arange(80), n, p)[holds].sum() >= 0.95
    # and on 2000 simulated campaigns
    hits = np.random.default_rng(7).binomial(n, p, size=2000)
    assert np.mean(holds[hits]) >= 0.95
    for bad in ((3, 2), (-1, 5), (1.0, 5), (True, 5)):
        with pytest.raises(ValueError):
            clopper_pearson(*bad)


def test_the_clustered_bootstrap_on_a_worked_example_and_against_clopper_pearson():
    # three locations of 10 plants: 0, 0 and 3 collided. A resample draws 3 with replacement; the
    # pooled rate is (3 x how many times the third was drawn) / 30: 0 with probability (2/3)^3 = 0.296,
    # 0.1 with 3 (1/3)(2/3)^2 = 0.444, 0.2 with 0.222, 0.3 with 0.037
    ci = clustered_rate_interval([0, 0, 3], [10, 10, 10], np.random.default_rng(0), 0.90, resamples=200_000)
    assert ci.estimate == pytest.approx(0.1) and ci.n == 30
    assert ci.low == 0.0 and ci.high == pytest.approx(0.2)  # the 5 % and 95 % quantiles of that law
    rates = []
    rng = np.random.default_rng(1)
    for _ in range(3):
        rates.append(clustered_rate_interval([0, 0, 3], [10, 10, 10], rng, 0.5, resamples=200_000).high)
    assert rates == [pytest.approx(0.2)] * 3  # its 75 % quantile too
    # events spread evenly over locations: about Clopper-Pearson's width; piled at one location: far wider
    even = clustered_rate_interval(np.r_[np.ones(20), np.zeros(80)], np.full(100, 20),
                                   np.random.default_rng(2))
    piled = clustered_rate_interval(np.r_[20.0, np.zeros(99)], np.full(100, 20), np.random.default_rng(2))
    exact = clopper_pearson(20, 2000)
    assert even.estimate == piled.estimate == exact.estimate == 0.01
    assert 0.5 < (even.high - even.low) / (exact.high - exact.low) < 1.5
    assert piled.high - piled.low > 2.0 * (exact.high - exact.low)
    for events, trials in (([1, 2], [1]), ([3], [2]), ([0], [0])):
        with pytest.raises(ValueError):
            clustered_rate_interval(events, trials, np.random.default_rng(0))


def test_holm_on_a_worked_example_and_its_edges():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1: 0.02, 0.03, 0.06, 0.04, made non-decreasing: 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    out = holm([0.01, np.nan, 0.02])  # NaN: no test made, not counted
    assert out[0] == pytest.approx(0.02) and math.isnan(out[1]) and out[2] == pytest.approx(0.02)
    assert holm([]).size == 0 and holm([0.04]) == pytest.approx([0.04])
    # never below the raw p, never above Bonferroni's
    p = np.random.default_rng(3).uniform(0, 0.2, 30)
    assert np.all(holm(p) >= p) and np.all(holm(p) <= np.minimum(1.0, 30 * p) + 1e-15)
    with pytest.raises(ValueError):
        holm([1.2])


def test_wilcoxon_and_welch_are_scipys_with_their_edges(rng):
    a, b = rng.normal(0.30, 0.05, 40), rng.normal(0.32, 0.08, 40)
    assert wilcoxon_signed_rank(a, b) == pytest.approx(stats.wilcoxon(a, b).pvalue, rel=1e-12)
    assert wilcoxon_signed_rank(a, b, "less") == pytest.approx(stats.wilcoxon(a, b, alternative="less").pvalue)
    assert wilcoxon_signed_rank(a, a) == 1.0
    assert welch_t(a, b[:25]) == pytest.approx(stats.ttest_ind(a, b[:25], equal_var=False).pvalue, rel=1e-12)
    assert welch_t(a, b, "less") == pytest.approx(stats.ttest_ind(a, b, equal_var=False, alternative="less").pvalue)
    assert math.isnan(welch_t([1.0], [1.0, 2.0])) and welch_t([1.0, 1.0], [2.0, 2.0], "less") == 0.0
    with pytest.raises(ValueError, match="alternative"):
        welch_t(a, b, "lower")
    with pytest.raises(ValueError, match="paired"):
        wilcoxon_signed_rank(a, b[:3])


def test_a_campaigns_cvar_level_keys_its_cells_and_reaches_the_methods_that_solve_the_saa(monkeypatch):
    paper, other = CampaignConfig(), CampaignConfig(alpha=0.05)
    assert "alpha" not in paper.cell_key("ra-saa-fb", 0.2, 0)  # the paper's: the cells made before it stay valid
    assert other.cell_key("ra-saa-fb", 0.2, 0)["alpha"] == 0.05 and "-alpha0.05-" in other.run_name
    assert paper.run_name != other.run_name
    with pytest.raises(ValueError, match="alpha"):
        CampaignConfig(alpha=0.0)
    made = {}
    make = campaign.methods_registry.make_controller

    def spy(name, eps, profile="project"):
        made[name] = make(name, eps, profile)
        return made[name]

    monkeypatch.setattr(campaign.methods_registry, "make_controller", spy)
    run_cell("ra-saa-fb", 0.2, 0, 1, alpha=0.05)
    run_cell("mppi", 0.2, 0, 1, alpha=0.05)  # solves no SAA: nothing to set, nothing refused
    assert made["ra-saa-fb"].offline_planner.config.alpha == 0.05
    assert made["ra-saa-fb"].offline_planner.problem.config.alpha == 0.05


def test_summary_rows_layout_and_the_single_location_case():
    per_location = {("ra-saa-fb", 0.2, "e"): np.array([1.0]), ("mppi", 0.2, "e"): np.array([2.0])}
    rows = summary_rows(per_location, ("ra-saa-fb", "mppi"), (0.2,), ("e",))
    assert [(r["method"], r["eps"]) for r in rows] == [("ra-saa-fb", 0.2), ("mppi", 0.2)]
    assert rows[0] == {"method": "ra-saa-fb", "eps": 0.2, "e_mean": 1.0, "e_std": 0.0}
    assert rows[1]["e_std"] == 0.0 and math.isnan(rows[1]["e_p"]) and rows[1]["e_significant"] is False
    # without the reference in the run there is nothing to test against
    alone = summary_rows({("mppi", 0.2, "e"): np.array([2.0, 3.0])}, ("mppi",), (0.2,), ("e",))
    assert alone == [{"method": "mppi", "eps": 0.2, "e_mean": 2.5, "e_std": pytest.approx(0.5 ** 0.5)}]
    # the significance level is the paper's 5 %, strictly
    two = {("ra-saa-fb", 0.2, "e"): np.array([0.0, 1.0, 2.0]), ("mppi", 0.2, "e"): np.array([1.0, 2.0, 3.0])}
    p = summary_rows(two, ("ra-saa-fb", "mppi"), (0.2,), ("e",))[1]["e_p"]
    assert summary_rows(two, ("ra-saa-fb", "mppi"), (0.2,), ("e",), significance=p)[1]["e_significant"] is False
    assert summary_rows(two, ("ra-saa-fb", "mppi"), (0.2,), ("e",), significance=p * 1.001)[1]["e_significant"]


def test_clearance_edges():
    y = np.zeros((2, 5, 3))
    none = signed_clearance(y, np.zeros((0, 3)))
    assert none.shape == (2, 5) and np.all(none == -math.inf)
    touching = uuv_at([(0.0, 2.0), (1.0, 2.0)])  # the first touches the circle's top
    m = run_metrics([0.0, 0.1], touching, (1.0, 2.0, 1.0), [0.0, 3.0, 1.0])  # a flat (3,) obstacle is one row
    assert m.min_clearance_m == 0.0 and not m.collision  # touching is not entering
    assert clearance_m(touching, [[0.0, 3.0, 1.0]]).tolist() == [0.0, pytest.approx(math.sqrt(2.0) - 1.0)]


def test_run_metrics_edges():
    states = uuv_at([(0.0, 3.0), (1.0, 3.0)])
    m = run_metrics([2.0, 3.0], states, (1.0, 3.0, 1.0), np.zeros((0, 3)))  # two states are enough
    assert m.duration_s == 1.0 and m.final_error_m == 0.0 and m.min_clearance_m == math.inf and not m.collision
    assert m.as_dict() == {"final_error_m": 0.0, "min_clearance_m": math.inf, "collision": False,
                           "energy_n2s": pytest.approx(882.0 ** 2), "energy_ns": pytest.approx(882.0),
                           "duration_s": 1.0, "dwell_s": 0.0, "final_error_end_m": 0.0, "dwell_drift_max_m": 0.0}
    with pytest.raises(ValueError, match="^a run needs at least two states to be scored$"):
        run_metrics([0.0], states[:1], (1.0, 3.0, 1.0), np.zeros((0, 3)))


# -- campaign cells: keyed by everything that determines them, validated on load ----------------------------
def test_a_cell_is_refused_naming_what_does_not_match_this_campaign(tmp_path):
    write_cells(tmp_path, {"ra-saa-fb": np.full((6, 4), 0.5), "mppi": np.full((6, 4), 0.7)})
    path = cell_file(tmp_path, CONFIG, "mppi", 0.2, 2)
    good = json.loads(path.read_text())
    key = CONFIG.cell_key("mppi", 0.2, 2)
    assert campaign.check_cell(good, key) is None
    broken = {
        "seed": ({**good, "seed": 7}, "seed is 7"),
        "models": ({**good, "models": 5}, "models is 5"),
        "short": ({**good, "collision": good["collision"][:2]}, "collision is not a list of 4"),
        "nan": ({**good, "energy_n2s": [float("nan")] * 4}, "energy_n2s has a value that is not a finite"),
        "text": ({**good, "final_error_m": ["0.5"] * 4}, "final_error_m has a value that is not a finite"),
        "collision 2": ({**good, "collision": [2, 0, 0, 0]}, "collision has a value other than 0 or 1"),
        "gains": ({**good, "gains": {"kp": [1.0] * 4, "kd": [0.0] * 4}}, "gains is"),
        "old format": ({k: v for k, v in good.items() if k != "format"}, "format is None"),
        "list": ([1, 2], "not a JSON object"),
        # each accepted silently, or a traceback in evaluate.py, once
        "negative error": ({**good, "final_error_m": [-1.0] * 4}, "final_error_m has a value outside [0, 1e+06]"),
        "huge energy": ({**good, "energy_ns": [1e308] * 4}, "energy_ns has a value outside"),
        "models 2.0": ({**good, "models": 4.0}, "models is 4.0, this campaign's is 4"),
        "true error": ({**good, "final_error_m": [True] * 4}, "final_error_m has a value that is not a finite"),
        "garbage paths": ({**good, "paths_y": "abc"}, "paths_y is not"),
        "ragged paths": ({**good, "paths_y": [[[0, 1, 2]], [[0, 1]]]}, "paths_y is not"),
    }
    for name, (payload, reason) in broken.items():
        assert reason in campaign.check_cell(payload, key), name
    for text, reason in (("", "unreadable"), (path.read_text()[:40], "unreadable"), ("{}", "format is None")):
        path.write_text(text)
        assert reason in campaign.load_cell(path, key)[1]
        with pytest.raises(ValueError, match=r"cell \('mppi', 0.2, 2\)"):
            aggregate(CONFIG, tmp_path)
    assert campaign.load_cell(tmp_path / "nowhere.json", key) == (None, "missing")


def test_a_resumed_campaign_never_reuses_cells_of_other_settings_and_recomputes_corrupt_ones(tmp_path, caplog):
    """The same --out with another seed or models must not reuse the old cells, and a corrupt one is recomputed."""
    base = CampaignConfig(locations=2, models=2, eps=(0.2,), methods=("astar-pid-cbf",))
    first = campaign.run_campaign(base, tmp_path, workers=1, progress=False)
    other_seed = CampaignConfig(locations=2, models=2, eps=(0.2,), methods=("astar-pid-cbf",), seed=7)
    resumed = campaign.run_campaign(other_seed, tmp_path, workers=1, progress=False)
    fresh = campaign.run_campaign(other_seed, tmp_path / "fresh", workers=1, progress=False)
    assert resumed["config"]["seed"] == 7 and resumed["rows"][0]["final_error_m_mean"] == \
        fresh["rows"][0]["final_error_m_mean"] != first["rows"][0]["final_error_m_mean"]
    more_models = campaign.run_campaign(CampaignConfig(locations=2, models=3, eps=(0.2,), methods=("astar-pid-cbf",)),
                                        tmp_path, workers=1, progress=False)
    assert all(len(c["final_error_m"]) == 3 for c in campaign.load_cells(
        CampaignConfig(locations=2, models=3, eps=(0.2,), methods=("astar-pid-cbf",)), tmp_path).values())
    assert more_models["config"]["models"] == 3
    # corrupt the first campaign's two cells: truncated, and a well-formed file of other settings
    loc0, loc1 = (cell_file(tmp_path, base, "astar-pid-cbf", 0.2, loc) for loc in (0, 1))
    loc0.write_text(loc0.read_text()[:25])
    loc1.write_text(json.dumps({**json.loads(loc1.read_text()), "seed": 3}))
    with caplog.at_level("WARNING", logger=campaign.__name__):
        again = campaign.run_campaign(base, tmp_path, workers=1, progress=False)
    assert "recomputing cell ('astar-pid-cbf', 0.2, 0) (unreadable" in caplog.text
    assert "recomputing cell ('astar-pid-cbf', 0.2, 1) (seed is 3" in caplog.text
    assert numbers_of(again) == numbers_of(first)
    loc0.unlink()
    loc0.mkdir()  # a folder where the cell's file belongs once crashed evaluate.py
    (loc0 / "x").write_text("")
    caplog.clear()
    with caplog.at_level("WARNING", logger=campaign.__name__):
        assert numbers_of(campaign.run_campaign(base, tmp_path, workers=1, progress=False)) == numbers_of(first)
    assert "is a folder" in caplog.text and loc0.is_file()


def numbers_of(summary):
    return [{k: v for k, v in r.items() if "time_s" not in k} for r in summary["rows"]]


@pytest.mark.parametrize("bad, message", [
    ({"locations": 0}, "locations must be a whole number >= 1"),
    ({"models": 0}, "models must be a whole number >= 1"),
    ({"seed": -1}, "seed must be a whole number >= 0"),
    ({"eps": ()}, "eps must be one or more distinct levels"),
    ({"eps": (1.5,)}, r"eps \(relative parameter uncertainty\) must be in \[0, 1\)"),
    ({"methods": ("nope",)}, "unknown method 'nope'"),
    ({"dt_s": 0.0}, r"dt_s must be in \(0, 1\] s"),
    ({"dt_s": 0.05, "physics_dt_s": 0.03}, "whole multiple of physics_dt_s"),
])
def test_campaign_settings_are_validated_when_made(bad, message):
    with pytest.raises(ValueError, match=message):
        CampaignConfig(**bad)


def test_both_energies_against_integrals_by_hand():
    """∫|f|² dt (the paper's text) and ∫|f| dt (the authors' figure), left Riemann sums, by hand."""
    states = uuv_at([(0.0, 3.0)] * 4)
    states[:, 8:12] = [[3.0, 4.0, 0.0, 0.0], [0.0, 0.0, 6.0, 8.0], [1.0, 1.0, 1.0, 1.0], [99.0, 0.0, 0.0, 0.0]]
    times = np.array([0.0, 0.5, 1.5, 2.0])  # uneven steps; the last state's force is never held
    assert energy_n2s(times, states) == pytest.approx(25.0 * 0.5 + 100.0 * 1.0 + 4.0 * 0.5)
    assert energy_ns(times, states) == pytest.approx(5.0 * 0.5 + 10.0 * 1.0 + 2.0 * 0.5)
    m = run_metrics(times, states, (0.0, 3.0, 0.0), np.zeros((0, 3)))
    assert (m.energy_n2s, m.energy_ns) == (pytest.approx(114.5), pytest.approx(13.5))


def test_the_dwell_is_scored_after_t_f_and_only_there():
    path = [(0.0, 3.0), (0.5, 3.0), (1.0, 3.0), (1.0, 3.1), (1.0, 3.3), (1.2, 3.0)]  # arrive at t = 2, then drift
    states = uuv_at(path, vessel_x=1.0)
    times = np.arange(6.0)
    m = run_metrics(times, states, (1.0, 3.0, 1.0), np.array([[1.0, 3.2, 0.15]]), t_f_s=2.0)
    assert m.final_error_m == 0.0 and m.duration_s == 2.0 and m.dwell_s == 3.0
    assert m.dwell_drift_max_m == pytest.approx(0.3) and m.final_error_end_m == pytest.approx(0.2)
    # the dwell enters the obstacle at (1.0, 3.2) (radius 0.15): after t_f, so not scored, as in the paper
    assert not m.collision and m.min_clearance_m == pytest.approx(0.05)


def test_a_campaign_dwell_adds_the_hold_and_leaves_the_t_f_metrics_as_they_were():
    """The campaign measures at t_f, as the paper does; a dwell only adds what happens after."""
    plain = run_cell("ra-saa-fb", 0.2, 3, models=3)
    dwell = run_cell("ra-saa-fb", 0.2, 3, models=3, dwell_s=3.0)
    for key in ("final_error_m", "collision", "energy_ns", "energy_n2s", "min_clearance_m"):
        assert dwell[key] == plain[key], key  # same plants and noise, cut at t_f
    assert "final_error_end_m" not in plain
    assert all(end < tf for end, tf in zip(dwell["final_error_end_m"], dwell["final_error_m"]))  # it closes in
    assert all(0.0 < d < 1.0 for d in dwell["dwell_drift_max_m"])
