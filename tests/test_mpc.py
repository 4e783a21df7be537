"""The core's state copy (SeatCore.clone_from) and the preview-MPC baseline built on it."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from nss_gym import evaluation as nss_eval
from nss_gym.envs.core import EnvConfig, SeatCore
from nss_gym.kernel import HAVE_NUMBA

BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
#: every part of the state a step reads: ensemble seats, per-plant valves, noisy sensors, the guard and a twin
CLONE_CFG = dict(
    plant="ensemble",
    valve_jitter=0.5,
    sensor_noise=True,
    weighted_obs=True,
    action_mode="residual",
    guard=True,
    reward_baseline="passive",
    peak_penalty=5.0,
    travel_penalty=3.0,
    bump_probability=0.5,
)


def _core(n, backend, seed0=0, road_window=1024, **kw):
    core = SeatCore(n, EnvConfig(backend=backend, **{**CLONE_CFG, **kw}), road_window=road_window)
    for i in range(n):
        core.rngs[i] = np.random.default_rng(seed0 + i)
    core.reset_plants(np.arange(n))
    return core


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_cloned_row_steps_bit_identically_to_its_source(backend):
    src = _core(3, backend, road_window=256)  # 20 samples a step: the window moves 3 times in the 47 steps
    rng = np.random.default_rng(7)
    for _ in range(17):
        src.step(rng.uniform(-1, 1, 3))
    # other scenarios, roads, members and valves in every row; the whole road ahead, while src moves on in windows
    dst = _core(4, backend, seed0=100, road_window=None)
    dst.clone_from(src, 1, [0, 2])
    np.testing.assert_array_equal(dst.observe()[[0, 2]], src.observe()[[1, 1]])
    for k in range(30):
        a = rng.uniform(-1, 1, 3)
        obs, rew, term, _, info = src.step(a)
        d_obs, d_rew, d_term, _, d_info = dst.step(np.array([a[1], 0.3, a[1], -0.2]))
        for r in (0, 2):
            assert np.array_equal(d_obs[r], obs[1]), f"step {k}, row {r}: the observation differs"
            assert d_rew[r] == rew[1] and d_term[r] == term[1]
            for key, v in info.items():
                assert d_info[key][r] == v[1], f"step {k}, row {r}: info {key} differs"
    assert dst.scenario[0] == src.scenario[1]
    assert not np.array_equal(dst.observe()[1], obs[1])  # the rows left out kept their own episode


def test_clone_copies_only_the_road_asked_for_and_holds_the_last_sample_past_the_end():
    src = _core(1, "numpy", bump_probability=1.0)
    dst = _core(2, "numpy", seed0=5, road_window=None)
    with pytest.raises(ValueError, match="whole road"):
        _core(1, "numpy").clone_from(src, 0, [0])  # a core of road windows cannot take a whole road
    before = dst.roads[0].copy()
    m = src.cfg.samples_per_step
    dst.clone_from(src, 0, [0], steps_ahead=10)
    np.testing.assert_array_equal(dst.roads[0, : 10 * m + 1], src.roads[0, : 10 * m + 1])
    np.testing.assert_array_equal(dst.roads[0, 10 * m + 1 :], before[10 * m + 1 :])  # left as it was
    src.steps[0] = src.cfg.max_episode_steps - 5  # 5 steps from the end of src's road
    dst.clone_from(src, 0, [1])
    tail = src.make_road(src.scenario[0])[-(5 * m + 1) :]
    np.testing.assert_array_equal(dst.roads[1, : tail.shape[0]], tail)
    assert np.all(dst.roads[1, tail.shape[0] :] == tail[-1])
    assert dst.steps[1] == 0


def test_clone_each_is_a_clone_from_of_every_plant():
    """clone_each(src, k): plant i into rows i k .. (i + 1) k - 1, every array of the state, the twin's, the road
    and the generators as src.n calls of clone_from give them, to the bit."""
    src = _core(3, "numpy", road_window=256)
    rng = np.random.default_rng(7)
    for _ in range(17):
        src.step(rng.uniform(-1, 1, 3))
    each, one = (_core(6, "numpy", seed0=100, road_window=None) for _ in range(2))
    each.clone_each(src, 2, steps_ahead=40)
    for i in range(3):
        one.clone_from(src, i, [2 * i, 2 * i + 1], steps_ahead=40)
    for core in (lambda c: c, lambda c: c.twin):
        a, b = core(each), core(one)
        for name in ("_plant_values", "_p_opt_stale", "x", "_sensors", "_past", "_ahead_now", "roads", "road_base",
                     "_refill_at", "steps", "_trace"):  # fmt: skip
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert np.array_equal(a.filter.state, b.filter.state) and a.scenario == b.scenario
    assert [g.bit_generator.state for g in each.rngs] == [g.bit_generator.state for g in one.rngs]
    assert np.array_equal(each.step(np.zeros(6))[1], one.step(np.zeros(6))[1])
    with pytest.raises(ValueError, match="k must be the rows a plant, 6 / 3"):
        each.clone_each(src, 3)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda d, s: d.clone_from(s, 3, [0]), "src_row must be an integer within"),
        (lambda d, s: d.clone_from(s, 0, [2]), "rows must lie within"),
        (lambda d, s: d.clone_from(s, 0, []), "rows must be a non-empty"),
        (lambda d, s: d.clone_from(s, 0, [True]), "rows must be a non-empty"),
        (lambda d, s: d.clone_from(s, 0, [0], steps_ahead=0), "steps_ahead must be an integer"),
        (lambda d, s: d.clone_from("core", 0, [0]), "src must be a SeatCore"),
        (lambda d, s: d.clone_each("core", 2), "src must be a SeatCore"),
        (lambda d, s: d.clone_each(s, 2, steps_ahead=0), "steps_ahead must be an integer"),
        (lambda d, s: d.clone_from(SeatCore(1, EnvConfig(control_hz=100.0)), 0, [0]), "same plant parameters"),
    ],
)
def test_clone_refuses_bad_input(call, message):
    src = _core(1, "numpy")
    dst = _core(2, "numpy")
    with pytest.raises(ValueError, match=message):
        call(dst, src)


# --- the preview MPC ---------------------------------------------------------------------------------------
def _short_study(classes="C"):
    from nss_gym import study

    return replace(study.StudyConfig(seeds=1, duration_s=6.0, base_seed=2020), discard_s=1.0), classes


def test_preview_mpc_is_no_worse_than_passive_optimum_on_a_short_road():
    """Clairvoyant, with a short horizon and few samples (the bound's settings are eval.py's, checked there)."""
    from agents import PreviewMPC, get_policy
    from nss_gym import rollout
    from nss_gym.sim import PlantParams

    cfg, classes = _short_study("BD")
    params = PlantParams()
    passive = rollout.run_road_study(get_policy("passive-optimum"), cfg, params, masses=(75.0,), classes=classes)
    mpc = PreviewMPC(horizon_s=0.2, samples=8, iterations=1)
    ours = rollout.run_road_study(mpc, cfg, params, masses=(75.0,), classes=classes)
    assert np.all(ours["rms"] < passive["rms"]), (ours["rms"], passive["rms"])
    assert np.all(ours["end_stop_hits"] <= passive["end_stop_hits"])
    pressure = ours["out"]["pla_pressure_bar"]
    assert pressure.min() >= 1.0 - 1e-9 and pressure.max() <= 8.0 + 1e-9  # the env's pressure limits [bar abs]
    assert np.ptp(pressure[:, 50:], axis=1).min() > 0.1  # it does control: not the constant optimum


def test_the_gauss_newton_model_is_the_cost_and_its_step_lowers_it():
    """The planner's residuals square-sum to the comfort part of the rollout's cost (what Gauss-Newton minimises),
    their finite-difference Jacobian predicts a small change of plan to first order, and one round from the
    passive optimum finds a plan of lower cost for every plant."""
    from agents import PreviewMPC

    src = _core(2, "numba", plant="nominal", action_mode="absolute", guard=False, reward_baseline="none",
                peak_penalty=0.0, travel_penalty=0.0)  # fmt: skip
    for _ in range(60):
        src.step(src.action_from_pressure(src.p_opt))
    mpc = PreviewMPC(horizon_s=0.3, samples=6, iterations=1)
    mpc.bind(src)
    center = np.repeat(src.p_opt[:, None], mpc.h, axis=1)
    basis = mpc._interp
    plans = np.stack([center, center + 0.05e5 * basis[1], center + 0.10e5 * basis[1]], axis=1)  # 3 plans
    plans = np.concatenate([plans, plans[:, :1], plans[:, :1], plans[:, :1]], axis=1)[:, : mpc.samples]
    cost, res = mpc._rollout(plans, residuals=True)
    # no end-stop contact on this stretch (the penalty would show as a cost above the squares): cost = comfort
    np.testing.assert_allclose(np.sum(res**2, axis=2), cost, rtol=1e-12)
    jac = (res[:, 1] - res[:, 0]) / 0.05e5  # d residuals / d knot 1 [1/Pa]
    predicted = res[:, 0] + 0.10e5 * jac
    change = np.linalg.norm(res[:, 2] - res[:, 0], axis=1)
    assert np.all(change > 0)  # the pressure moves the seat
    assert np.all(np.linalg.norm(res[:, 2] - predicted, axis=1) < 0.05 * change)  # first order: within 5 %
    best = mpc._gauss_newton(center)
    best_cost = mpc._rollout(np.repeat(best[:, None], mpc.samples, axis=1))[:, 0]
    assert np.all(best_cost < 0.99 * cost[:, 0]), (best_cost, cost[:, 0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_jacobian_rollout_branching_off_the_centre_is_the_full_rollout_bit_for_bit(backend):
    """The Jacobian's plans branch off the centre's trajectory where they first differ (SeatCore.copy_state):
    costs and residuals are those of stepping every plan from the start, bit for bit."""
    from agents import PreviewMPC

    src = _core(3, backend, plant="nominal", action_mode="absolute", guard=False, reward_baseline="none",
                peak_penalty=0.0, travel_penalty=0.0)  # fmt: skip
    rng = np.random.default_rng(3)
    for _ in range(40):
        src.step(rng.uniform(-1, 1, 3))
    mpc = PreviewMPC(horizon_s=0.5, samples=6)
    mpc.bind(src)
    basis = mpc._interp
    centre = np.clip(src.p_opt[:, None] + rng.normal(0.0, 2e5, (3, mpc.h)), src.pa, src.pmax)  # some at the limits
    probes = np.concatenate([centre[:, None], centre[:, None] + 0.05e5 * basis[None]], axis=1)
    probes = np.clip(probes, src.pa, src.pmax)
    cost, res = mpc._jacobian_rollout(probes)
    full_cost, full_res = mpc._rollout(probes, mpc.jacobian_planner, residuals=True)
    assert np.array_equal(cost, full_cost) and np.array_equal(res, full_res)
    assert not np.array_equal(res[:, 1], res[:, 0])  # the knots do move the seat
    with pytest.raises(ValueError, match="must pair up"):
        mpc.jacobian_planner.copy_state([0, 1], [2])
    with pytest.raises(ValueError, match="rows must lie within"):
        mpc.jacobian_planner.copy_state([0], [mpc.jacobian_planner.n])


@pytest.mark.parametrize("name", ["preview-mpc", "passive-optimum", "zero-stiffness"])
def test_a_row_wise_study_split_by_class_is_the_whole_study_bit_for_bit(name):
    """eval.py --ray runs a row-wise policy's road study as one task per class: joined, the parts are the whole
    (the MPC's plants keep their generators by their row numbers in the whole study)."""
    from agents import PreviewMPC, get_policy
    from nss_gym import rollout
    from nss_gym.sim import PlantParams

    cfg, classes = _short_study("ABCD")
    cfg = replace(cfg, seeds=2)
    params = PlantParams()

    def policy():
        return PreviewMPC(horizon_s=0.1, samples=6, iterations=1) if name == "preview-mpc" else get_policy(name)

    masses = (60.0, 90.0)
    whole = rollout.run_road_study(policy(), cfg, params, masses=masses, classes=classes)
    parts = [rollout.run_road_study(policy(), cfg, params, masses=masses, classes=classes, part=c) for c in "ABCD"]
    joined = rollout.join_parts(parts)
    assert joined.keys() == whole.keys() and joined["out"].keys() == whole["out"].keys()
    for key, v in whole.items():
        for k, w in v.items() if key == "out" else [(key, v)]:
            assert np.array_equal(joined["out"][k] if key == "out" else joined[k], w), (key, k)
    assert [c for c in joined["class"]] == [c for c in classes for _ in range(4)]
    with pytest.raises(ValueError, match="part must be one of"):
        rollout.run_road_study(policy(), cfg, params, masses=masses, classes="AB", part="C")
    chosen = [13, 2, 6]  # any cells, in any order: each as it ran in the whole
    some = rollout.run_road_study(policy(), cfg, params, masses=masses, classes=classes, rows=chosen)
    for key in ("rms", "end_stop_hits", "class", "mass_kg", "seed"):
        assert np.array_equal(some[key], whole[key][chosen]), key
    assert np.array_equal(some["aw"], whole["aw"][chosen])
    for bad in ([], [16], [-1], [1.5]):
        with pytest.raises(ValueError, match="rows must be indices within"):
            rollout.run_road_study(policy(), cfg, params, masses=masses, classes=classes, rows=bad)
    with pytest.raises(ValueError, match="part or rows"):
        rollout.run_road_study(policy(), cfg, params, masses=masses, classes=classes, part="A", rows=[0])


def test_preview_limits_what_the_planner_knows_of_the_road():
    """Past the preview the planner's road holds the last elevation seen; the rear wheels see a wheelbase longer."""
    from agents import PreviewMPC

    src = _core(2, "numpy", plant="nominal", action_mode="absolute", guard=False, reward_baseline="none",
                peak_penalty=0.0)  # fmt: skip
    for _ in range(20):
        src.step(np.zeros(2))
    mpc = PreviewMPC(horizon_s=1.0, samples=6, preview_s=0.1)
    mpc.bind(src)
    mpc._clone()
    fs, m = src.cfg.plant.fs_hz, src.cfg.samples_per_step
    k0 = 20 * m
    for i in range(2):
        rows = slice(6 * i, 6 * i + 6)
        truth = src.make_road(src.scenario[i])[k0 : k0 + 50 * m + 1]
        seen = mpc.planner.roads[rows, : 50 * m + 1]
        front = int(0.1 * fs)
        rear = int(0.1 * fs + src.cfg.plant.car.wheelbase_m / (src.scenario[i]["speed_kmh"] / 3.6) * fs)
        assert np.all(seen[:, : front + 1, :2] == truth[: front + 1, :2])
        assert np.all(seen[:, front:, :2] == truth[front, :2])
        assert np.all(seen[:, : rear + 1, 2:] == truth[: rear + 1, 2:])
        assert np.all(seen[:, rear:, 2:] == truth[rear, 2:])
        assert not np.all(truth[front:, 0] == truth[front, 0])  # the true road does go on changing
    clairvoyant = PreviewMPC(horizon_s=1.0, samples=6)
    clairvoyant.bind(src)
    clairvoyant._clone()
    np.testing.assert_array_equal(
        clairvoyant.planner.roads[6:, : 50 * m + 1], np.broadcast_to(truth, (6, *truth.shape))
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"horizon_s": 0.0}, "horizon_s must be within"),
        ({"samples": 2}, "samples must be an integer"),
        ({"samples": 5}, r"samples must be an integer within \[6, 1024\] for gauss-newton"),
        ({"samples": 4, "optimizer": "mppi"}, None),
        ({"optimizer": "newton"}, "optimizer must be one of gauss-newton, mppi"),
        ({"fd_bar": 0.0}, "fd_bar must be within"),
        ({"samples": 8.5}, "samples must be an integer"),
        ({"iterations": True}, "iterations must be an integer"),
        ({"preview_s": -0.1}, "preview_s must be within"),
        ({"horizon_s": 0.2, "knot_s": 0.5}, "knot_s must be within"),
        ({"knot_s": 0.05}, r"knot_s must be a whole number of control steps \(0.02 s at 50 Hz\), got 0.05 s"),
        ({"horizon_s": 0.55}, "horizon_s must be a whole number of control steps"),
        ({"sigma_bar": float("nan")}, "sigma_bar must be within"),
        ({"temperature": 0.0}, "temperature must be within"),
        ({"residual_range_bar": 0.0}, r"residual_range_bar must be within \[0.05, 10\] bar"),
        ({"residual_range_bar": True}, "residual_range_bar must be within"),
        ({"residual_range_bar": float("inf")}, "residual_range_bar must be within"),
    ],
)
def test_preview_mpc_refuses_bad_settings(kwargs, message):
    from agents import PreviewMPC

    if message is None:  # the least the other optimiser takes
        PreviewMPC(**kwargs)
        return
    with pytest.raises(ValueError, match=message):
        PreviewMPC(**kwargs)


@pytest.mark.parametrize(
    ("horizon_s", "knot_s"), [(0.5, 0.1), (0.5, 0.04), (1.0, 0.2), (0.5, 0.5), (0.06, 0.04), (0.04, 0.02)]
)
def test_every_knot_moves_the_plan_and_the_plan_interpolates_them(horizon_s, knot_s):
    """The knots-to-steps map of a bound planner: every knot moves some step (no dead knot, whose finite
    difference would be wasted), each step is a convex mix of its two knots, and knot k is whole at step k x
    knot_s: the plan is piecewise linear between knots knot_s apart."""
    from agents import PreviewMPC

    mpc = PreviewMPC(horizon_s=horizon_s, knot_s=knot_s, samples=6, iterations=1)
    mpc.bind(SeatCore(1, EnvConfig()))
    basis, h, ks = mpc._interp, mpc.h, mpc.knot_steps
    assert (h, ks) == (round(horizon_s * 50), round(knot_s * 50))  # 50 Hz control
    assert (
        basis.shape[1] == h and (basis.shape[0] - 2) * ks < h - 1 <= (basis.shape[0] - 1) * ks
    )  # the last knot reaches the last step, no further
    assert np.all(basis.max(axis=1) > 0), basis  # every knot moves the plan
    assert np.allclose(basis.sum(axis=0), 1.0) and basis.min() >= 0.0
    for k in range(basis.shape[0]):
        if k * ks < h:
            assert basis[k, k * ks] == 1.0


def test_gain_figure_of_eval_runs(tmp_path):
    """python -m nss_gym.figures OUT.png LABEL=results.json ...: a PNG, and a run of other cells refused."""
    import json

    from nss_gym import figures

    def run(gains, classes="ABCD"):
        rows = [
            {"road_class": c, "mass_kg": 75.0, "change_vs_passive_optimum_pct": g}
            for c, g in zip(classes, gains, strict=True)
        ]
        res = {"vs_passive_optimum": {"road": rows, "mean_change_vs_passive_optimum_pct": float(np.mean(gains))},
               "config": {"seeds": 1, "seed_base": 2020}}  # fmt: skip
        return res

    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(run([-5, -10, -8, -2])))
    b.write_text(json.dumps(run([-30, -40, -35, -20])))
    out = tmp_path / "gains.png"
    assert figures.main([str(out), f"agent={a}", f"bound={b}"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    b.write_text(json.dumps(run([-30, -40, -35], classes="ABC")))
    assert figures.main([str(tmp_path / "x.png"), f"agent={a}", f"bound={b}"]) == 2
    with pytest.raises(SystemExit):
        figures.main([str(out), str(a)])  # no label


@pytest.mark.parametrize("path", sorted(nss_eval.BOUND_DIR.glob("*.json")), ids=lambda p: p.name)
def test_regression_alarm_the_shipped_bound_is_of_this_plant_and_these_roads(path):
    """A regression alarm, not a check of the bound: agents/bound/*.json (the bounds a trained agent's gain is
    set against) was written by this code (eval.py --policy preview-mpc), so agreement says only that the plant
    and the roads have not changed since. passive-optimum's rms on each of its realisations is what this plant
    gives on that road now (rel 1e-9: machines differ by ~1e-14, docs/bound.md), and the bound beats it in every
    cell. Failing, it says the shipped bound is stale: re-run it (docs/bound.md), do not widen the tolerance."""
    from agents import get_policy
    from nss_gym import rollout, study
    from nss_gym.sim import PlantParams

    bound = json.loads(path.read_text())
    c = bound["config"]
    assert bound["policy"] == "preview-mpc" and c["mpc"]["preview_s"] is None  # the clairvoyant bound
    cfg = study.StudyConfig(seeds=c["seeds"], duration_s=c["duration_s"], base_seed=c["seed_base"])
    assert {k: c[k] for k in ("discard_s", "road_scale")} == {"discard_s": cfg.discard_s, "road_scale": cfg.road_scale}
    passive = rollout.run_road_study(get_policy("passive-optimum"), cfg, PlantParams())
    rows = bound["vs_passive_optimum"]["per_seed"]
    assert len(rows) == passive["rms"].size == 12 * c["seeds"]
    for r, cls, m, s, rms in zip(
        rows, passive["class"], passive["mass_kg"], passive["seed"], passive["rms"], strict=True
    ):
        assert (r["road_class"], r["mass_kg"], r["seed"]) == (cls, m, s)
        assert math.isclose(r["passive_optimum_rms"], rms, rel_tol=1e-9), (cls, m, s)
        assert r["policy_rms"] < rms


def test_a_bound_is_shipped():
    assert sorted(p.name for p in nss_eval.BOUND_DIR.glob("*.json")), "agents/bound/ holds no bound"


@pytest.mark.parametrize("optimizer", ["gauss-newton", "mppi"])
def test_a_plants_plan_does_not_depend_on_the_other_plants_in_the_core(optimizer):
    """A plant plans the same command whether it shares the core with others or is alone (with its row number in
    the whole): what lets eval.py --ray split a study, and a cell be re-run alone as it ran in the grid. At the
    bound's sizes (a 1.0 s horizon, 11 knots, 12 plants), where the planners' batches run on the threaded kernel
    and a lone plant's on the serial one."""
    from agents import PreviewMPC
    from nss_gym import rollout
    from nss_gym.sim import PlantParams

    cfg = rollout.env_config(PlantParams(), 6.0)
    whole = SeatCore(12, replace(cfg, action_mode="absolute"), road_window=None)
    for i in range(12):
        whole.rngs[i] = np.random.default_rng(i)
        whole.reset_plants([i], {"road_class": "ABCD"[i % 4], "mass_kg": 60.0 + 2.5 * i, "bump": False})
    for _ in range(10):  # away from the static start
        whole.step(whole.action_from_pressure(whole.p_opt + 0.3e5 * np.sin(np.arange(12))))
    kw = dict(horizon_s=1.0, samples=8, iterations=2, optimizer=optimizer)
    mpc = PreviewMPC(**kw)
    mpc.bind(whole)
    rows = (0, 5, 11)
    alone = [SeatCore(1, whole.cfg, road_window=None) for _ in rows]
    solo = [PreviewMPC(**kw) for _ in rows]
    for core, planner, i in zip(alone, solo, rows, strict=True):
        core.clone_from(whole, i, [0])
        planner.bind(core, row_ids=[i])
    for _ in range(3):  # a few steps: from the second on, the plans are no longer constant
        together = mpc.act(whole.observe())
        whole.step(whole.action_from_pressure(together))
        for core, planner, i in zip(alone, solo, rows, strict=True):
            cmd = planner.act(core.observe())
            assert cmd[0] == together[i], (i, cmd[0] - together[i])
            core.step(core.action_from_pressure(cmd))


def test_a_plans_cost_is_its_rewards_taken_off_step_by_step():
    """less_rewards takes the rewards off in step order, as the loop over steps it replaced did (the bound's
    numbers are that order's, to the bit)."""
    from agents.mpc import less_rewards

    rng = np.random.default_rng(0)
    cost, rewards = rng.normal(size=100), rng.normal(size=(50, 100)) * 10.0 ** rng.integers(-3, 4, (50, 100))
    expected = cost.copy()
    for row in rewards:
        expected -= row
    assert np.array_equal(less_rewards(cost, rewards), expected)


def test_the_mpc_plans_alike_on_a_core_with_a_penalty_twin_and_a_noisy_look_ahead():
    """Neither the source's penalty against its twin nor its look-ahead's noise is part of the planner's cost, so
    the plans on such a core are the plans on one without them (the planner's core once refused the first, and
    drew the second's noise from a clone's missing generator)."""
    from agents import PreviewMPC

    base = dict(plant="nominal", action_mode="absolute", guard=False, peak_penalty=0.0, preview_s=0.1)
    cores = [
        _core(2, "numpy", **base, reward_baseline="passive", penalty_baseline="passive", preview_noise_m=1e-3),
        _core(2, "numpy", **base, reward_baseline="none"),
    ]
    plans = []
    for core in cores:
        mpc = PreviewMPC(horizon_s=0.2, samples=6, iterations=1, preview_s=0.1)
        mpc.bind(core)
        for _ in range(3):
            core.step(core.action_from_pressure(mpc.act(core.observe())))
        plans.append(mpc.plan)
    np.testing.assert_array_equal(plans[0], plans[1])
    assert np.ptp(plans[0]) > 0.0  # the planner moved off the constant optimum


def test_a_residual_range_mpc_commands_the_optimum_plus_minus_its_range_and_binds_to_such_a_core_alone():
    """``residual_range_bar`` confines the planner to a residual-mode agent's commands: eval.py's core for it is a
    residual-mode core of that range (its env_kwargs), the PLA pressure stays within the optimum +- the range once
    the vented PLAs have filled, where the unconfined planner leaves that band on the same road, and it still
    controls. A core of another mode or range is refused."""
    from agents import PreviewMPC
    from nss_gym import rollout
    from nss_gym.isolator import optimum_pressure_pa
    from nss_gym.params import BAR
    from nss_gym.sim import PlantParams

    cfg, classes = _short_study("B")
    params = PlantParams()
    p_opt_bar = optimum_pressure_pa(75.0, params.isolator) / BAR
    kw = dict(horizon_s=0.2, samples=8, iterations=1)
    band = {}
    for r in (0.3, None):
        mpc = PreviewMPC(**kw, residual_range_bar=r)
        out = rollout.run_road_study(mpc, cfg, params, masses=(75.0,), classes=classes)
        band[r] = out["out"]["pla_pressure_bar"][:, 50:] - p_opt_bar  # from 1 s on: the PLAs filled
        if r is not None:  # and its candidates are scored as the core would command them
            assert (mpc.planner.cfg.action_mode, mpc.planner.cfg.residual_range_bar) == ("residual", r)
    assert np.abs(band[0.3]).max() <= 0.3 + 1e-9, np.abs(band[0.3]).max()
    assert np.ptp(band[0.3]) > 0.3  # it does control within the band
    assert np.abs(band[None]).max() > 0.3  # the band is a constraint on this road: unconfined, it leaves it
    for core_kw, mpc_r in (
        (dict(action_mode="absolute"), 0.3),
        (dict(action_mode="residual", residual_range_bar=2.0), 0.3),
    ):
        with pytest.raises(ValueError, match=r"the core needs action_mode=.residual. and residual_range_bar=0\.3"):
            PreviewMPC(**kw, residual_range_bar=mpc_r).bind(_core(1, "numpy", plant="nominal", guard=False, **core_kw))
