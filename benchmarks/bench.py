"""Speed and accuracy figures of nss-gym, beside Gymnasium's own envs, measured in one run on this machine.

    python benchmarks/bench.py                # everything (a few minutes on 2 cores)
    python benchmarks/bench.py --quick        # shorter timings, no eval grid
    python benchmarks/bench.py --json bench.json

Figures, not assertions: the targets of the performance issue are printed beside them.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


REPEATS = 3  #: each timing is the best of this many (the machine is shared: a slow repeat is another tenant's)


def timed_steps(step, n: int) -> float:
    """Calls per second of ``step`` over ``n`` calls (after one warm-up call), best of ``REPEATS``."""
    step()
    best = 0.0
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(n):
            step()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def single_env(n: int) -> dict:
    import gymnasium as gym

    import nss_gym  # noqa: F401

    out = {}
    for name, action in (
        ("NSSSeat-v0", np.array([0.41], dtype=np.float32)),
        ("Pendulum-v1", np.array([0.0], dtype=np.float32)),
    ):
        env = gym.make(name)
        env.reset(seed=0)

        def step(env=env, action=action):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset()

        out[name] = timed_steps(step, n)
    out["ratio"] = out["NSSSeat-v0"] / out["Pendulum-v1"]
    return out


def vector_env(sizes, n_calls: int) -> dict:
    import gymnasium as gym
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    import nss_gym  # noqa: F401

    out = {}
    for n in sizes:
        venv = gym.make_vec("NSSSeat-v0", num_envs=n)
        venv.reset(seed=0)
        a = np.full((n, 1), 0.41, dtype=np.float32)
        calls = max(3, n_calls // max(1, n // 64))
        core = venv.unwrapped.core
        if core.road_len < core.n_samples:  # road windows: every timing spans a window's move of every plant
            calls = max(calls, core.road_len // core.cfg.samples_per_step + 1)
        out[f"NSSSeat N={n}"] = n * timed_steps(lambda venv=venv, a=a: venv.step(a), calls)
        cp = CartPoleVectorEnv(num_envs=n)
        cp.reset(seed=0)
        ca = np.ones(n, dtype=np.int64)
        out[f"CartPole N={n}"] = n * timed_steps(lambda cp=cp, ca=ca: cp.step(ca), 200)
    return out


def _with_kernel_before(core) -> None:
    """Step ``core`` (and its twin) with the kernel as it was before the structure-of-arrays rewrite."""
    import kernel_before

    from nss_gym import kernel

    k, kb = kernel.compiled(), kernel_before.compiled()
    for c in (core, core.twin) if core.twin is not None else (core,):
        fn, fixed = c._kernel_call
        c._kernel_call = (kb.env_step_parallel if fn is k.env_step_parallel else kb.env_step_serial, fixed)
        c._rollout_fn = None  # rollout then takes its steps one at a time, with the kernel before


def _vector_env(n: int, before: bool):
    """``gym.make_vec("NSSSeat-v0", num_envs=n)``; ``before``: as it stepped before the structure-of-arrays
    kernel and the rings (the old kernel, and windows moved a plant at a time by streams without rings)."""
    import gymnasium as gym

    import nss_gym  # noqa: F401
    from nss_gym.envs.scenarios import Scenarios

    ring_length = Scenarios.ring_length
    if before:
        Scenarios.ring_length = lambda self: 0
    try:
        venv = gym.make_vec("NSSSeat-v0", num_envs=n)
    finally:
        Scenarios.ring_length = ring_length
    if before:
        _with_kernel_before(venv.unwrapped.core)
    return venv


#: How far the old kernel's rewards may lie from the new one's (relative), as tests/test_kernel.py's rtol
REWARD_RTOL = 1e-9


def step_cost(sizes, n_calls: int) -> dict:
    """The vector env's cost per plant and control step [us] at each size, now and as it stepped before the
    structure-of-arrays kernel and the rings, measured in turn in this run (each timing spans a window move of
    every plant where the core has windows, and a block of road noise drawn by each), and the largest difference
    of their rewards over the timed steps."""
    from nss_gym import road

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    out = {}
    for n in sizes:
        row, rewards = {}, {}
        for which in ("now", "before"):
            venv = _vector_env(n, which == "before")
            venv.reset(seed=0)
            a = np.full((n, 1), 0.41, dtype=np.float32)
            core = venv.unwrapped.core
            calls = max(3, n_calls // max(1, n // 64))
            if core.road_len < core.n_samples:  # a window move of every plant, and a block of noise drawn by each
                # (a ring's block lasts NOISE_BLOCK samples: timed over fewer steps, most plants would draw none)
                calls = max(calls, max(core.road_len, road.NOISE_BLOCK) // core.cfg.samples_per_step + 1)
            got = []
            row[which] = 1e6 / (n * timed_steps(lambda venv=venv, a=a, got=got: got.append(venv.step(a)[1]), calls))
            rewards[which] = np.concatenate(got)
            venv.close()
        row["speed_up"] = row["before"] / row["now"]
        row["max_reward_difference"] = float(np.max(np.abs(rewards["now"] - rewards["before"])))
        # the same model to rounding: the kernel's pressure ratios and tanh are its own arithmetic (within a few
        # ulps of the old kernel's libm calls), so the rewards may differ in their last digits, never more than
        # test_kernel's tolerance against the numpy reference (rtol 1e-9); past it a figure would compare another
        # computation (the old kernel reading a layout it no longer matches)
        bound = REWARD_RTOL * max(1.0, float(np.max(np.abs(rewards["before"]))))
        if not row["max_reward_difference"] <= bound:
            raise RuntimeError(
                f"at N={n} the old kernel's rewards differ from the new one's by up to "
                f"{row['max_reward_difference']:.3g} (more than {bound:.3g}): the old kernel no longer reads the new "
                "layouts (benchmarks/kernel_before.py), so its timings would compare another computation"
            )
        out[n] = row
    return out


def mpc_step_cost(n_steps: int) -> dict:
    """The preview MPC of the shipped bound (1.0 s horizon, its other settings the defaults) driving 4 plants:
    seconds per control step, now and with the kernel before the structure-of-arrays rewrite, in turn."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from agents.mpc import PreviewMPC
    from nss_gym.envs.core import EnvConfig, SeatCore

    out = {}
    for which in ("now", "before"):
        core = SeatCore(4, EnvConfig(action_mode="absolute", road_classes="D"))
        for i in range(4):
            core.rngs[i] = np.random.default_rng(i)
        core.reset_plants(np.arange(4))
        mpc = PreviewMPC(horizon_s=1.0)
        mpc.bind(core)
        if which == "before":
            for planner in (mpc.planner, mpc.jacobian_planner):
                _with_kernel_before(planner)
        obs = core.observe()
        core.step(core.action_from_pressure(mpc.act(obs)))  # warm-up (and compile)
        t0 = time.perf_counter()
        for _ in range(n_steps):
            core.step(core.action_from_pressure(mpc.act(core.observe())))
        out[which] = (time.perf_counter() - t0) / n_steps
    out["speed_up"] = out["before"] / out["now"]
    return out


def blas() -> list:
    """Which BLAS numpy runs here (threadpoolctl's report: library, version, kernel, threads), with
    OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE as set in this process's environment."""
    import threadpoolctl

    info = [
        {k: d.get(k) for k in ("internal_api", "version", "architecture", "num_threads")}
        for d in threadpoolctl.threadpool_info()
    ]
    return [*info, {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}]


def ppo(total: int, n_envs: int) -> dict:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from nss_gym.envs import NSSSeatSB3VecEnv

    out = {}
    for name, env in (
        ("NSSSeat-v0", NSSSeatSB3VecEnv(num_envs=n_envs)),
        ("Pendulum-v1", make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0)),
    ):
        best = 0.0
        for _ in range(2):  # best of two (a shared machine), each a fresh model
            model = PPO("MlpPolicy", env, n_steps=256, batch_size=256, seed=0, device="cpu", verbose=0)
            t0 = time.perf_counter()
            model.learn(total_timesteps=total)
            best = max(best, model.num_timesteps / (time.perf_counter() - t0))
        out[name] = best
    out["ratio"] = out["NSSSeat-v0"] / out["Pendulum-v1"]
    return out


def training_rate(
    algo: str, total: int | None, hyperparams: tuple[str, ...] = (), threads: int | None = None, rounds: int = 3
) -> dict:
    """train.py's rate against its own envs' (issue: training throughput). The yml's env arguments and n_envs;
    the batched env alone (uniform random actions, its own resets as training meets them) and train.py's model on
    the same envs (VecMonitor and VecNormalize as train.py wraps them; train.py's torch threads, or ``threads``, for
    the updates and one while collecting, as train.py's thread_phases sets them),
    timed over ``total`` env steps after a warm-up (one rollout for PPO, learning_starts for SAC: the learner's
    steady rate). ``total`` None: two 20 s episodes per env, so the timed steps meet every env's reset twice.
    train.py's callbacks (held-out evaluations, checkpoints) are left out: they run every 50k/100k steps.
    ``hyperparams``: train.py's ``--hyperparams`` words over the yml's (``("batch_size:1024",)``, say), to time
    another setting. The two are timed in turn, ``rounds`` times (env alone, then training, then again), and the
    ratio is the median of each round's: this machine's speed moves by up to 3x within an hour, so a ratio of two
    figures taken minutes apart says more about the machine than about the learner."""
    if not (isinstance(rounds, int) and 1 <= rounds <= 20):
        raise ValueError(f"rounds must be a whole number within [1, 20], got {rounds!r}")
    with tempfile.TemporaryDirectory() as tmp:  # the run's folder (only TensorBoard writes there), removed after
        return _training_rate(algo, total, Path(tmp) / "run", hyperparams, threads, rounds)


def _training_rate(
    algo: str, total: int | None, out: Path, hyperparams: tuple[str, ...], threads: int | None, rounds: int
) -> dict:
    import torch

    from agents import trained, training
    from nss_gym.envs import NSSSeatSB3VecEnv

    argv = ["--algo", algo, "--out", str(out), "--no-progress"]
    argv += ["--hyperparams", *hyperparams] if hyperparams else []
    argv += ["--threads", str(threads)] if threads is not None else []
    args = training.parse_args(argv)
    torch.set_num_threads(args.threads)
    plan = training.plan_run(args)
    algo_cls = trained.algo_class(algo)
    s = training.run_settings(args, plan, algo_cls)
    env = NSSSeatSB3VecEnv(s.n_envs, **s.env_kwargs)
    env.seed(0)
    env.reset()
    if total is None:
        total = 2 * env.core.cfg.max_episode_steps * s.n_envs
    rng = np.random.default_rng(0)
    n_calls = max(1, total // s.n_envs)
    actions = rng.uniform(-1.0, 1.0, (n_calls, s.n_envs, 1)).astype(np.float32)
    for a in actions[:20]:  # warm-up: the compiled kernel loaded, the first steps' allocations made
        env.step(a)
    venv, _ = training.make_envs(s.n_envs, s.env_kwargs, s.normalize, 0, s.gamma, 6.0, s.deploy)
    model, venv = training.build_model(args, plan, s, algo_cls, venv)
    on_policy = hasattr(model, "rollout_buffer")  # one rollout; an off-policy learner: past learning_starts
    warm = s.n_envs * model.n_steps if on_policy else model.learning_starts + s.n_envs
    phases = training.thread_phases(args.threads)  # as train.py runs it: one torch thread while collecting
    model.learn(total_timesteps=warm, callback=phases)
    alone, learning = [], []
    for _ in range(rounds):  # in turn, so that both figures of a round meet the machine at the same speed
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        alone.append(n_calls * s.n_envs / (time.perf_counter() - t0))
        start, t0 = model.num_timesteps, time.perf_counter()
        model.learn(total_timesteps=total, reset_num_timesteps=False, callback=phases)
        learning.append((model.num_timesteps - start) / (time.perf_counter() - t0))
    ratios = [t / e for t, e in zip(learning, alone, strict=True)]
    return {"n_envs": s.n_envs, "threads": args.threads, "steps": total, "env_alone": float(np.median(alone)),
            "training": float(np.median(learning)), "ratio": float(np.median(ratios)), "rounds_env_alone": alone,
            "rounds_training": learning, "rounds_ratio": ratios}  # fmt: skip


def training_section(quick: bool) -> dict:
    """Section 8: training_rate for PPO and SAC, printed."""
    out = {a: training_rate(a, n) for a, n in (("ppo", 16_384 if quick else None), ("sac", 2_048 if quick else 8_192))}
    print(
        "8. training (the yml's env arguments and n_envs, train.py's torch threads), env-steps/s: the batched env "
        f"alone (random actions; PPO: {'no reset in the --quick steps' if quick else 'two resets per env'}) and "
        "train.py's model learning on the same envs (callbacks left out)"
    )
    for a, r in out.items():
        print(
            f"     {a.upper()} (n_envs {r['n_envs']}, {r['threads']} torch threads): env alone {r['env_alone']:,.0f}, "
            f"training {r['training']:,.0f}, "
            f"ratio {r['ratio']:.3f}" + ("   target >= 0.5" if a == "ppo" else "   (reported)")
        )
        print(
            f"       medians of {len(r['rounds_ratio'])} rounds of {r['steps']:,} steps each, timed in turn; each "
            "round's ratio: " + ", ".join(f"{x:.3f}" for x in r["rounds_ratio"])
        )
    return out


def eval_grid() -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, str(ROOT / "eval.py"), "--policy", "passive-optimum", "--no-figures", "--out", d],
            check=True,
            capture_output=True,
            cwd=ROOT,
        )
        return time.perf_counter() - t0


def accuracy(duration_s: float, road_class: str = "D") -> dict:
    """The 1 kHz RK4 core against solve_ivp on one road of ``road_class`` at its paper speed (A: where the seat
    sticks most, so the friction's regularised sign matters most; D: where it travels most)."""
    from nss_gym import comfort, optimum_pressure, road, sim

    speed = road.PAPER_SPEEDS_KMH[road_class]
    consts = road.iso8608_constants(road_class, road.PAPER_ROAD_SCALE[road_class])
    r = road.random_road(road_class, speed, duration_s, 1000.0, 2.559, np.random.default_rng(2), constants=consts)
    plant = sim.make_plant([75.0, 75.0], [True, False])
    p0 = optimum_pressure(75.0).p0_pa

    def rms(a):
        aw = comfort.weight(a, 1000.0)
        return np.sqrt(np.mean(aw[:, 1000:] ** 2, axis=1))

    t0 = time.perf_counter()
    fast = rms(sim.simulate(r, p0, plant)["seat_acc_m_s2"])
    t_fast = time.perf_counter() - t0
    half = rms(
        sim.simulate(r, p0, sim.make_plant([75.0, 75.0], [True, False], sim.PlantParams(substeps=2)))["seat_acc_m_s2"]
    )
    ref = rms(sim.simulate_reference(r, p0, plant, rtol=1e-9)["seat_acc_m_s2"])
    return {
        "wk_rms_nss": float(fast[0]),
        "rel_err_vs_solve_ivp_nss": float(abs(fast[0] / ref[0] - 1)),
        "rel_err_vs_solve_ivp_conventional": float(abs(fast[1] / ref[1] - 1)),
        "rel_change_halving_step_nss": float(abs(half[0] / fast[0] - 1)),
        "core_seconds": t_fast,
    }


def first_call() -> dict:
    """Seconds from a fresh process to the first step: with an empty numba cache (a fresh install: everything
    compiles, into a temporary cache) and again with that cache (every later process)."""
    code = (
        "import time; t = time.perf_counter(); import numpy as np, gymnasium as gym, nss_gym; "
        "e = gym.make('NSSSeat-v0'); e.reset(seed=0); e.step(np.zeros(1, dtype=np.float32)); "
        "print(time.perf_counter() - t)"
    )
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for key in ("cold_s", "cached_s"):
            res = subprocess.run(
                [sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT, env=env
            )
            out[key] = float(res.stdout.strip().splitlines()[-1])
    return out


def env_memory() -> dict:
    """Peak resident memory [MB] of a fresh process that makes the env, resets it and steps it 100 times (Linux)."""
    out = {}
    for key, make in (
        ("single", "e = gym.make('NSSSeat-v0'); a = np.zeros(1, dtype=np.float32)"),
        ("vector_1024", "e = gym.make_vec('NSSSeat-v0', num_envs=1024); a = np.zeros((1024, 1), dtype=np.float32)"),
    ):
        code = (  # VmHWM, not ru_maxrss: the latter keeps the forking parent's peak across exec
            f"import numpy as np, gymnasium as gym, nss_gym; {make}; e.reset(seed=0); "
            "[e.step(a) for _ in range(100)]; "
            "print(next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM')) / 1024)"
        )
        res = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT)
        out[key] = float(res.stdout.strip().splitlines()[-1])
    return out


def kernel_breakdown(n_calls: int) -> dict:
    """Where a single-env step's time goes [us per control step], from calls of the compiled step itself:
    the whole step, the call alone (the plant left inactive), and the step with the NSS seat force swapped
    for the conventional seat's linear one (so the difference is the 81 NSS seat-force evaluations: 4 RK4
    stages x 20 samples + the sensors' reading). Plus one seat-force evaluation alone, in a compiled loop, and
    a plant's in a block of plants (kernel._block_forces, vectorised: the vector env's), and the rate the latter
    caps a batch at."""
    import gymnasium as gym
    import numba

    import nss_gym  # noqa: F401
    from nss_gym import kernel

    env = gym.make("NSSSeat-v0")
    env.reset(seed=0)
    core = env.unwrapped._core
    fn, fixed = core._kernel_call
    a = np.array([0.41])
    obs = np.empty(core._obs_shape, dtype=np.float32)
    out = np.empty(core._out_shape)
    on, off = np.ones(1, dtype=bool), np.zeros(1, dtype=bool)
    nss_row = kernel.PLANT_ROWS.index("nss")

    def call(active):
        if core.steps[0] >= core.cfg.max_episode_steps:
            core.steps[0] = 0
        fn(a, active, core._no_noise, core._no_twin, 0, False, obs, out, *fixed)

    res = {"step_us": 1e6 / timed_steps(lambda: call(on), n_calls)}
    res["call_only_us"] = 1e6 / timed_steps(lambda: call(off), n_calls)
    core._plant_values[nss_row] = 0.0
    res["step_linear_seat_us"] = 1e6 / timed_steps(lambda: call(on), n_calls)
    core._plant_values[nss_row] = 1.0
    seat = kernel._seat_force
    c = core._packed[-1]

    @numba.njit
    def many(n, c, ps0):  # independent evaluations: the throughput a batch of plants sees
        s = 0.0
        for k in range(n):
            s += seat(0.005 + 1e-9 * k, 0.01, 6e5, ps0, 75.0, True, c[5], c[12], c[15], c)
        return s

    ps0 = float(core.ps0[0])
    many(10, c, ps0)
    best = min(_timeit(lambda: many(1_000_000, c, ps0)) for _ in range(REPEATS))
    res["seat_force_ns"] = best * 1e3
    block = kernel._block_forces  # a block of 64 plants, as the vector env takes them: its loops vectorised

    @numba.njit(error_model="numpy")
    def blocks(reps, f, zs, zsd, p, ps0, m, nss, seat, c, tmp):
        for _ in range(reps):
            block(f, 1, zs, zsd, p, ps0, m, nss, seat, c, tmp)

    nb = kernel.BLOCK
    zs, zsd = np.linspace(-0.02, 0.02, nb), np.linspace(0.03, -0.03, nb)
    args = (np.empty((4, nb)), zs, zsd, np.full(nb, 6e5), np.full(nb, ps0), np.full(nb, 75.0), np.ones(nb, bool),
            np.tile(np.array([[c[5]], [c[12]], [c[15]]]), (1, nb)), c, np.empty((2, nb)))  # fmt: skip
    blocks(1, *args)
    best = min(_timeit(lambda: blocks(20_000, *args)) for _ in range(REPEATS))
    res["block_seat_force_ns"], res["block_plants"] = best / (20_000 * nb) * 1e9, nb
    per_step = 81 * res["block_seat_force_ns"] * 1e-3
    res["vector_ceiling_env_steps_per_s"] = (os.cpu_count() or 1) * 1e6 / per_step
    return res


def _timeit(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def machine() -> dict:
    import gymnasium
    import stable_baselines3
    import torch

    info = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cores": os.cpu_count(),
        "numpy": np.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
    }
    try:
        import numba

        info["numba"] = numba.__version__
    except ImportError:
        info["numba"] = None
    return info


def against_before(quick: bool) -> dict:
    """Sections 2b and 2c, printed: the step's cost per plant and the preview MPC's control step, now and before."""
    c = step_cost((1, 64, 1024, 4096), 50 if quick else 300)
    print(
        "2b. the step's cost per plant [us], now and as it stepped before the structure-of-arrays kernel and the "
        "rings (old kernel, windows moved one plant at a time), in turn (target at N=1024: before / now >= 5):"
    )
    for n, row in c.items():
        print(
            f"     N={n:<5d} now {row['now']:8.2f}   before {row['before']:8.2f}   before / now {row['speed_up']:6.2f}"
            f"   rewards differ by at most {row['max_reward_difference']:.1e}"
        )
    mp = mpc_step_cost(2 if quick else 5)
    print(
        f"2c. the preview MPC (1.0 s horizon) driving 4 plants, per control step: now {mp['now']:.3f} s, before "
        f"{mp['before']:.3f} s, before / now {mp['speed_up']:.2f}   target >= 3"
    )
    return {"step_cost_us": c, "mpc_step_s": mp}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter timings; skips the eval grid")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args(argv)
    q = args.quick
    res = {"machine": machine(), "blas": blas()}
    print("machine:", res["machine"])
    print("BLAS (threadpoolctl; the kernel's own loops use none):", res["blas"])
    res["first_call_s"] = first_call()
    f = res["first_call_s"]
    print(
        f"first call (import, make, reset, step; fresh process): {f['cold_s']:.2f} s with an empty numba cache, "
        f"{f['cached_s']:.2f} s cached   target <= 10 s"
    )
    res["single_env_steps_per_s"] = single_env(300 if q else 2000)
    s = res["single_env_steps_per_s"]
    print(
        f"1. single env via gym.make: NSSSeat-v0 {s['NSSSeat-v0']:,.0f} steps/s, Pendulum-v1 {s['Pendulum-v1']:,.0f}, "
        f"ratio {s['ratio']:.3f}   target >= 1.0 (0.5 to call it done)"
    )
    res["vector_env_steps_per_s"] = vector_env((1, 64, 1024), 50 if q else 300)
    v = res["vector_env_steps_per_s"]
    print(
        "2. vector env, env-steps/s (targets: NSSSeat N=1024 >= 1,000,000, and >= N=64's; N=1024 moves its road "
        "windows within the timing, N=64 made its whole roads at reset, outside it):"
    )
    for k, x in v.items():
        print(f"     {k:18s} {x:14,.0f}")
    print(f"     N=1024 / N=64      {v['NSSSeat N=1024'] / v['NSSSeat N=64']:14.3f}")
    res.update(against_before(q))
    res["ppo_steps_per_s"] = ppo(2048 if q else 8192, 4)
    p = res["ppo_steps_per_s"]
    print(
        f"3. SB3 PPO (n_envs 4, n_steps 256): NSSSeat-v0 {p['NSSSeat-v0']:,.0f} steps/s, "
        f"Pendulum-v1 {p['Pendulum-v1']:,.0f}, ratio {p['ratio']:.3f}   target >= 0.9"
    )
    if not q:
        res["eval_grid_s"] = eval_grid()
        print(f"4. full default eval grid: {res['eval_grid_s']:.1f} s   target <= 20 s")
    for c in "DA":
        res["accuracy" if c == "D" else f"accuracy_{c}"] = a = accuracy(10.0 if q else 20.0, c)
        print(
            f"5{'' if c == 'D' else 'b'}. accuracy, {'10' if q else '20'} s class {c}, 75 kg: Wk rms rel. error vs "
            f"solve_ivp (rtol 1e-9) NSS {a['rel_err_vs_solve_ivp_nss']:.2e}, conventional "
            f"{a['rel_err_vs_solve_ivp_conventional']:.2e}; halving the step {a['rel_change_halving_step_nss']:.2e}"
            "   target <= 2e-3"
        )
    res["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    res["env_peak_memory_mb"] = env_memory()
    e = res["env_peak_memory_mb"]
    print(
        f"6. peak memory: this process (torch and SB3 included) {res['peak_memory_mb']:.0f} MB; a fresh process "
        f"with the single env {e['single']:.0f} MB, with the vector env of 1024 plants {e['vector_1024']:.0f} MB"
    )
    res["kernel_breakdown"] = kernel_breakdown(500 if q else 3000)
    k = res["kernel_breakdown"]
    print(
        f"7. where a single-env step goes [us]: compiled step {k['step_us']:.2f} (of it the call alone "
        f"{k['call_only_us']:.2f}; with a linear seat force instead of the NSS one {k['step_linear_seat_us']:.2f}); "
        f"one NSS seat-force evaluation {k['seat_force_ns']:.0f} ns alone, {k['block_seat_force_ns']:.1f} ns a plant "
        f"in a block of {k['block_plants']} (x 81 per step = {81e-3 * k['block_seat_force_ns']:.2f} us), so on "
        f"{os.cpu_count()} cores the seat force alone caps a batch at {k['vector_ceiling_env_steps_per_s']:,.0f} "
        "env-steps/s"
    )
    res["training_rate"] = training_section(q)
    if args.json:
        from nss_gym.io import write_json

        write_json(args.json, res)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
