"""What each observation slot means, and the end-stop term of the reward, on both backends.

tests/test_kernel.py holds the compiled step equal to the numpy reference; that cannot see a mistake the two
share (the seat and floor accelerations swapped in both, say). Here each slot of :data:`nss_gym.sim.OBS_FIELDS`
is checked, by its name, against the plant's own state after the step -- and, where one exists, against a second
route to the same quantity that does not pass through the observation code: the next step's recorded samples,
the batch Wk filter over the recorded history, the valve's first-order lag, the air spring's levelling.
"""

from __future__ import annotations

import numpy as np
import pytest

from nss_gym import comfort, kernel, sim
from nss_gym.envs.core import WEIGHTED_FIELD, EnvConfig, SeatCore
from nss_gym.isolator import levelling_pressure_pa
from nss_gym.params import BAR

BACKENDS = ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not kernel.HAVE_NUMBA, reason="no numba"))]
SLOT = {name: i for i, (name, *_) in enumerate((*sim.OBS_FIELDS, WEIGHTED_FIELD))}
MASSES_KG = (55.0, 75.0, 105.0)
#: float32 observations: a relative tolerance of a few float32 ulps, an absolute one below any reading's noise
RTOL, ATOL = 3e-7, 1e-6


def make_core(backend: str, **kw) -> SeatCore:
    core = SeatCore(3, EnvConfig(backend=backend, episode_s=6.0, weighted_obs=True, **kw), road_window=None)
    for i, m in enumerate(MASSES_KG):
        core.rngs[i] = np.random.default_rng(10 + i)
        core.reset_plants([i], {"road_class": "D", "mass_kg": m, "bump": False})
    return core


def plant_readings(core: SeatCore) -> dict:
    """The plant's own quantities at the core's state, by name, from the state vector and sim.derivatives at the
    road sample under the wheels (its rate over the last sample, as a sensor sees it)."""
    k = core.steps * core.cfg.samples_per_step - core.road_base.astype(np.int64)
    rows = np.arange(core.n)
    z0, z0_prev = core.roads[rows, k], core.roads[rows, k - 1]
    xdot, _ = sim.derivatives(core.x, z0, (z0 - z0_prev) * core.cfg.plant.fs_hz, core.pressure, core.plant)
    jb = core.plant.car.seat_row
    q, q_dot = core.x[:, : sim.N_DOF], core.x[:, sim.VEL : sim.VEL + sim.N_DOF]
    return {
        "zs_mm": 1e3 * (core.x[:, sim.SEAT] - q @ jb),  # Eq 9: the passenger's height over the cushion's mount
        "zs_dot_m_s": core.x[:, sim.VEL + sim.SEAT] - q_dot @ jb,
        "seat_acc_m_s2": xdot[:, sim.VEL + sim.SEAT],  # the passenger's own acceleration
        "floor_acc_m_s2": xdot[:, sim.VEL : sim.VEL + sim.N_DOF] @ jb,  # the car body's, under the seat
        "pla_pressure_bar": core.pressure / BAR,
        "ps0_bar": core.ps0 / BAR,
        "aw_m_s2": core.aw,
    }


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_observation_slot_is_the_plant_quantity_its_name_says(backend):
    core = make_core(backend, action_mode="absolute")
    n_sub, fs = core.cfg.samples_per_step, core.cfg.plant.fs_hz
    assert list(SLOT) == [*(name for name, *_ in sim.OBS_FIELDS), "aw_m_s2"] and core.cfg.obs_dim == len(SLOT)
    core.record = True
    # step 1: from vented PLAs, a command of 5 bar abs: the pressure is the valve's first-order lag after 20 ms
    p_cmd = 5.0 * BAR
    obs = core.step(core.action_from_pressure(np.full(3, p_cmd)))[0]
    history = [core.samples["seat_acc_m_s2"].copy()]
    tau = np.array([sc["valve_time_constant_s"] for sc in core.scenario])
    lag = p_cmd + (core.pa - p_cmd) * np.exp(-n_sub / fs / tau)
    np.testing.assert_allclose(obs[:, SLOT["pla_pressure_bar"]], lag / BAR, rtol=RTOL)
    assert np.all(np.abs(lag - p_cmd) > 0.5 * BAR)  # the lag is seen: 50 ms against a 20 ms step
    # the air spring's levelled pressure tells the mass: the levelling valve's pressure for each passenger
    ps0 = [levelling_pressure_pa(m, core.cfg.plant.isolator) / BAR for m in MASSES_KG]
    np.testing.assert_allclose(obs[:, SLOT["ps0_bar"]], ps0, rtol=RTOL)
    assert np.all(np.diff(obs[:, SLOT["ps0_bar"]]) > 0.3)  # heavier passenger, higher pressure
    moving = np.zeros(len(SLOT))
    for k in range(60):
        before = obs
        obs, *_, info = core.step(core.action_from_pressure(core.pressure.copy()))  # the pressure held
        history.append(core.samples["seat_acc_m_s2"].copy())
        want = plant_readings(core)
        for name, i in SLOT.items():
            np.testing.assert_allclose(obs[:, i], want[name], rtol=RTOL, atol=ATOL, err_msg=f"{name}, step {k}")
        np.testing.assert_allclose(info["zs_m"], want["zs_mm"] / 1e3, rtol=1e-12, atol=1e-15)
        # a second route to the seat's acceleration: this step's first recorded sample is the passenger's
        # acceleration at the state the last observation read (the seat force does not see the road's rate)
        np.testing.assert_allclose(before[:, SLOT["seat_acc_m_s2"]], history[-1][:, 0], rtol=1e-5, atol=ATOL,
                                   err_msg=f"step {k}")  # fmt: skip
        moving = np.maximum(moving, np.abs(obs - before).max(axis=0))
    assert np.all(moving[:4] > 1e-3)  # travel, rate and both accelerations moved on the class D road
    # a_w: the batch ISO 2631-1 Wk filter (scipy's sosfilt, from rest) over every recorded seat acceleration
    aw = comfort.weight(np.concatenate(history, axis=1), fs)
    assert aw.shape == (3, 61 * n_sub)
    np.testing.assert_allclose(obs[:, SLOT["aw_m_s2"]], aw[:, -1], rtol=1e-5, atol=ATOL)
    assert np.all(np.abs(aw[:, -1]) > 1e-3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_end_stop_cost_is_its_penalty_times_the_share_of_samples_in_contact(backend):
    """Plants started beyond their end stops (+41 mm and leaving, -45 mm at rest; the third as reset): the step's
    end-stop cost is end_stop_penalty x (samples on an end stop) / (samples per step), the samples counted by
    sim.simulate from the same state at the same (held) pressure; its reward is the comfort cost plus that."""
    penalty = 7.0
    core = make_core(backend, action_mode="absolute", end_stop_penalty=penalty, travel_penalty=0.0)
    n_sub = core.cfg.samples_per_step
    core.x[0, sim.SEAT] += 0.041  # the passenger 1 mm past the upper stop, leaving it at 0.2 m/s: a few samples
    core.x[0, sim.VEL + sim.SEAT] -= 0.2
    core.x[1, sim.SEAT] -= 0.045  # 5 mm into the lower stop, at rest: every sample
    x0, p_held = core.x.copy(), core.pressure.copy()
    roads = core.roads[:, : n_sub + 1].copy()
    _, reward, _, _, info = core.step(core.action_from_pressure(p_held))
    ref = sim.simulate(roads, p_held, core.plant, x0=x0, backend="numpy")  # the plants at rest in the stops
    contacts = ref["end_stop"][:, 1:].sum(axis=1)  # the states after each sample, as the step counts them
    assert 0 < contacts[0] < n_sub // 2 and contacts[1] == n_sub and contacts[2] == 0
    np.testing.assert_allclose(info["end_stop_cost"], penalty * contacts / n_sub, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(info["end_stop"], contacts > 0)
    np.testing.assert_allclose(reward, -(info["comfort_cost"] + info["end_stop_cost"]), rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_history_steps_carries_the_earlier_readings_and_the_actions_as_applied(backend):
    """``history_steps=K``: the observation is today's readings, then the K readings before them (newest first)
    and the last K actions, clipped to [-1, 1] as applied; at reset the past is the first reading repeated (the
    seat stood still) and actions of 0. The readings now are bit for bit those of the same plants without it,
    and a plant left out of a step keeps its past."""
    k, d = 3, len(SLOT)
    plain, deep = make_core(backend, sensor_noise=True), make_core(backend, sensor_noise=True, history_steps=k)
    assert deep.cfg.obs_dim == d * (k + 1) + k
    lo, hi = deep.cfg.obs_bounds()
    assert lo.shape == (deep.cfg.obs_dim,) and np.array_equal(lo[-k:], -np.ones(k))
    assert np.array_equal(hi[:d], hi[d : 2 * d])
    seen, applied = [plain.observe()], []
    got = deep.observe()
    np.testing.assert_array_equal(got[:, :d], seen[0])
    np.testing.assert_array_equal(got[:, d : (k + 1) * d], np.tile(seen[0], k))
    np.testing.assert_array_equal(got[:, (k + 1) * d :], 0.0)
    rng = np.random.default_rng(5)
    for step in range(6):
        a = rng.uniform(-1.5, 1.5, (3, 1))  # out of range too: the past holds what was applied
        active = np.array([True, step != 2, True])  # plant 1 sits out step 2
        o_plain = plain.step(a, active)[0]
        got = deep.step(a, active)[0]
        np.testing.assert_array_equal(got[:, :d], o_plain)
        seen.append(o_plain)
        applied.append(np.where(active, np.clip(a[:, 0], -1, 1), np.nan))
        np.testing.assert_array_equal(got, deep.observe())
    for i in range(3):  # each plant's own past: the steps it took
        took = [j for j in range(len(applied)) if not np.isnan(applied[j][i])]
        readings = [seen[0][i]] * k + [seen[j + 1][i] for j in took]  # its readings, oldest first
        np.testing.assert_array_equal(got[i, d : (k + 1) * d], np.concatenate(readings[-k - 1 : -1][::-1]))
        actions = [applied[j][i] for j in took][::-1][:k]
        np.testing.assert_allclose(got[i, (k + 1) * d :], actions, rtol=1e-7)
    twin = make_core(backend, sensor_noise=True, history_steps=k)
    twin.clone_from(deep, 1, [0])
    np.testing.assert_array_equal(twin.observe()[0], got[1])
    deep.copy_state([2], [0])
    np.testing.assert_array_equal(deep.observe()[0], got[2])
    with pytest.raises(ValueError, match=r"history_steps must be a whole number within \[0, 100\]"):
        EnvConfig(history_steps=2.5)
