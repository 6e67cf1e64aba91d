"""Batched SDE rollouts and the hybrid (slack/taut) plant."""
import dataclasses
import os

import numpy as np
import pytest

from uuv_feedback.law import FeedbackLaw
from uuv_sim.integrate import em_step, open_loop, rollout
from uuv_sim.plant import HybridPlant, catch_tether, simulate_open_loop
from uuv_sim.model import N_BODY_PARAMS, NUMPY_OPS, SCALAR_OPS, ModelParams, rest_state, state_derivative
from uuv_sim.uncertainty import ModelBatch, NoiseConfig, sample_models

P = ModelParams()


def test_rollout_batched_equals_one_by_one(rng):
    models = sample_models(rng, 8, 0.3)
    x0 = rest_state((0.5, 3.0, 0.0))
    inc = NoiseConfig().process_increments(rng, 40, 8, 0.05)
    law = FeedbackLaw()
    hold = lambda k, x: law(P.gravity_trim(), x0, x.T).T  # noqa: E731
    batch = rollout(x0, hold, models, 0.05, 40, inc)
    for i in range(8):
        one = rollout(x0, hold, models.subset(i), 0.05, 40, inc[:, :, i:i + 1])
        assert np.allclose(one.states[0], batch.states[i], atol=1e-12)


def test_em_step_is_euler_plus_noise(rng):
    x = rest_state((0.5, 3.0, 0.0))
    u = P.gravity_trim() + [10.0, 20.0, 30.0, 40.0]
    dW = [0.01, 0.02, 0.5, 0.04]
    nxt = np.array(em_step(list(x), list(u), P.view(), 0.05, dW, SCALAR_OPS))
    expected = x + 0.05 * state_derivative(x, u)
    expected[4:8] += [0.01, 0.02, 0.02, 0.04]  # taut: the winch takes r_dot's increment
    assert np.allclose(nxt, expected, atol=1e-14)
    assert nxt[1] == nxt[2] and nxt[5] == nxt[6]


def test_noise_spreads_and_noise_free_is_deterministic(rng):
    models = ModelBatch.expected(P, np.zeros((0, 3)), 50)
    x0 = rest_state((0.0, 3.0, 0.0))
    pol = open_loop(np.tile(P.gravity_trim(), (100, 1)))
    quiet = rollout(x0, pol, models, 0.05, 100)
    assert np.allclose(quiet.states, x0, atol=1e-12)
    inc = NoiseConfig().process_increments(rng, 100, 50, 0.05)
    noisy = rollout(x0, pol, models, 0.05, 100, inc)
    # every step is the noise-free Euler step plus exactly the increment D dW (the winch takes r_dot's)
    for k in (0, 37, 99):
        xk = list(noisy.xs[k])
        quiet_step = np.array(em_step(xk, list(noisy.us[k]), models.view(), 0.05, None, NUMPY_OPS))
        jump = noisy.xs[k + 1] - quiet_step
        assert np.allclose(jump[[4, 5, 6, 7]], inc[k][[0, 1, 1, 3]], rtol=0, atol=1e-15)
        assert np.all(jump[[0, 1, 2, 3, 8, 9, 10, 11]] == 0.0)
    # and the spread of theta after 5 s is the size this diffusion makes, not zero
    assert 0.002 < noisy.states[:, -1, 0].std() < 0.01  # measured: 0.0047 rad


def test_hybrid_plant_holds_trim_and_matches_taut_model():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 1)
    x0 = rest_state((0.0, 3.0, 0.0))
    x0[4] = 0.1
    plant = HybridPlant(models, x0, NoiseConfig.off(), np.random.default_rng(0), physics_dt_s=1e-3)
    ev = plant.advance(P.gravity_trim(), 1.0)
    assert ev.slack_onsets.sum() == 0 and ev.end_stops.sum() == 0
    taut = rollout(x0, open_loop(np.tile(P.gravity_trim(), (1000, 1))), models, 1e-3, 1000)
    assert np.allclose(plant.state, taut.states[0, -1], atol=1e-3)  # RK4 vs Euler at 1 ms


def test_single_and_batched_plant_agree():
    models = sample_models(np.random.default_rng(3), 3, 0.3)
    x0 = rest_state((0.5, 3.0, 0.0))
    batch = HybridPlant(models, x0, NoiseConfig.off(), np.random.default_rng(0))
    batch.advance(P.gravity_trim() + [0, 0, 1500, 0], 0.5)
    for i in range(3):
        one = HybridPlant(models.subset(i), x0, NoiseConfig.off(), np.random.default_rng(0))
        one.advance(P.gravity_trim() + [0, 0, 1500, 0], 0.5)
        assert np.allclose(one.state, batch.state[i], atol=1e-12)
        assert one.slack == batch.slack[i]


def test_paying_out_fast_slackens_and_reeling_in_retensions():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 1)
    x0 = rest_state((0.0, 3.0, 0.0))
    plant = HybridPlant(models, x0, NoiseConfig.off(), np.random.default_rng(0))
    ev = plant.advance(P.gravity_trim() + [0, 0, 5000.0, 0], 0.5)  # the winch pays out faster than the UUV sinks
    assert ev.slack_onsets.sum() == 1 and plant.slack
    s = plant.state
    assert s[2] > s[1] and s[6] > s[5]  # more tether out than the UUV has taken
    back = plant.advance(np.array([0.0, 0.0, -3000.0, 0.0]), 3.0)  # reel in
    assert back.retensions.sum() >= 1 and not plant.slack
    s = plant.state
    assert s[1] == s[2] and s[5] == s[6]


def test_catch_conserves_momentum():
    p = P.view()
    s = list(rest_state((0.0, 3.0, 0.0)))
    s[1], s[2], s[5], s[6] = 3.001, 3.0, 1.2, -0.4  # UUV ran out past the tether, faster than the winch
    caught, hit = catch_tether(s, True, p, SCALAR_OPS)
    assert hit
    assert caught[5] == caught[6] and caught[1] == caught[2] == 3.0
    assert p.m * s[5] + p.M_l * s[6] == pytest.approx((p.m + p.M_l) * caught[5], rel=1e-15)
    # energy is lost in the inelastic catch, not gained
    before = 0.5 * p.m * s[5] ** 2 + 0.5 * p.M_l * s[6] ** 2
    after = 0.5 * (p.m + p.M_l) * caught[5] ** 2
    assert after < before
    # moving apart: no catch
    s[5] = -1.0
    _, hit = catch_tether(s, True, p, SCALAR_OPS)
    assert not hit
    # batched arrays take the same code path
    arr = [np.array([v, v]) for v in caught]
    _, hit = catch_tether(arr, np.array([True, False]), p, NUMPY_OPS)
    assert hit.tolist() == [False, False]


def test_plant_survives_reel_in_into_the_hull_and_refuses_nan():
    models = ModelBatch.expected(dataclasses.replace(P), np.zeros((0, 3)), 1)
    x0 = rest_state((0.0, 2.0, 0.0))
    plant = HybridPlant(models, x0, NoiseConfig(), np.random.default_rng(0))
    ev = plant.advance(np.array([0.0, 0.0, -3000.0, 0.0]), 5.0)
    assert ev.end_stops.sum() > 0
    assert np.all(np.isfinite(plant.state)) and plant.state[1] == pytest.approx(plant.min_radius_m)
    with pytest.raises(ValueError, match="NaN"):
        plant.advance(np.array([np.nan, 0, 0, 0]), 0.1)


def test_simulate_open_loop_reports_events(rng):
    models = sample_models(rng, 4, 0.2)
    x0 = rest_state((0.0, 3.0, 0.0))
    u = np.tile(P.gravity_trim() + [0, 0, 5000.0, 0], (10, 1))
    states, events = simulate_open_loop(x0, u, models, NoiseConfig.off(), rng)
    assert states.shape == (4, 11, 12)
    assert np.all(events.slack_onsets >= 1)


@pytest.mark.skipif(os.environ.get("UUV_COMPILE") == "0", reason="compiling is switched off (mutation runs)")
def test_the_native_plant_step_equals_casadi_and_the_batched_numpy_code(monkeypatch):
    from uuv_sim.codegen import NativeFunction
    from uuv_sim.plant import compiled_substeps

    fn = compiled_substeps(1e-3, 5, P.min_radius_m)
    native = NativeFunction(fn)
    assert native.native  # gcc is part of the set-up
    rng = np.random.default_rng(4)
    x = rest_state((0.5, 3.0, 0.0)) + rng.normal(0, 0.05, 12)
    args = (x, 0.0, np.array(P.view(), dtype=float)[:N_BODY_PARAMS], P.gravity_trim() + [30.0, -20.0, 2500.0, 100.0],
            rng.normal(0, 0.01, (4, 5)))
    for a, b in zip(native(*args), fn.call([np.asarray(v, dtype=float) for v in args])):
        assert np.array_equal(a, np.asarray(b))
    # with compiling off it falls back to CasADi's own call, same numbers
    monkeypatch.setenv("UUV_COMPILE", "0")
    interpreted = NativeFunction(fn)
    assert not interpreted.native
    for a, b in zip(native(*args), interpreted(*args)):
        assert np.array_equal(a, b)


@pytest.mark.skipif(os.environ.get("UUV_COMPILE") == "0", reason="compiling is switched off (mutation runs)")
def test_parallel_builders_of_one_object_compile_it_once_and_all_load_it(tmp_path, monkeypatch):
    import ctypes
    import subprocess
    import time
    from concurrent.futures import ThreadPoolExecutor

    from uuv_sim import codegen

    monkeypatch.setenv("UUV_CACHE_DIR", str(tmp_path))  # an empty cache, as on a fresh machine
    compiles = []
    run = subprocess.run

    def slow_gcc(cmd, **kwargs):
        compiles.append(cmd)
        time.sleep(0.3)  # long enough for every builder to arrive while the first compiles
        return run(cmd, **kwargs)

    monkeypatch.setattr(codegen.subprocess, "run", slow_gcc)
    code = b"double twice(double x) { return 2.0 * x; }\n"
    with ThreadPoolExecutor(4) as pool:
        paths = list(pool.map(lambda _: codegen.build_shared(code, "twice"), range(4)))
    assert len(compiles) == 1 and len(set(paths)) == 1 and paths[0] is not None
    twice = ctypes.CDLL(paths[0]).twice
    twice.restype, twice.argtypes = ctypes.c_double, [ctypes.c_double]
    assert twice(3.5) == 7.0
    assert codegen.build_shared(code, "twice") == paths[0] and len(compiles) == 1  # built: only loaded
