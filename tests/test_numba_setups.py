"""The package on the numba set-ups users have: a read-only install, no numba wanted, NUMBA_DISABLE_JIT, and a
corrupt cache. Each runs in a fresh process (numba reads its settings once, at import)."""

import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from nss_gym import kernel

ROOT = Path(__file__).resolve().parents[1]
needs_numba = pytest.mark.skipif(not kernel.HAVE_NUMBA, reason="numba not installed")


def run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-W", "always", "-c", textwrap.dedent(code)], cwd=ROOT, text=True,
                          capture_output=True, env={**os.environ, **env}, timeout=300)  # fmt: skip


@needs_numba
def test_a_read_only_install_compiles_without_a_cache_and_warns_once():
    """No cache locator usable (numba's answer on a read-only install with no writable cache folder): the env is
    still made, the kernel is jitted without a disk cache, and one warning says so."""
    r = run("""
        import numba.core.caching as caching
        caching.CacheImpl._locator_classes = []  # nowhere numba can write
        from nss_gym.envs import NSSSeatEnv
        from nss_gym import kernel
        env = NSSSeatEnv(episode_s=6.0)  # backend auto: the compiled kernel
        assert env._core.use_kernel and "no locator available" in kernel.CACHE_PROBLEM
        import numpy as np
        env.reset(seed=0)
        env.step(np.zeros(1, np.float32))  # compiles, with no cache to write to
        assert {type(d._cache).__name__ for d in kernel._dispatchers()} == {"NullCache"}
        print("made")
    """)
    assert r.returncode == 0 and r.stdout.strip() == "made", r.stderr
    assert r.stderr.count("numba cannot write its cache here") == 1
    assert r.stderr.count(kernel.COMPILE_NOTICE) == 1  # every process compiles here: it says so, once


@needs_numba
def test_a_first_call_that_compiles_says_so_and_a_cached_one_does_not(tmp_path):
    """With an empty cache, a process that compiles two entry points (the env step, the study's simulate) says so
    once; a process on the cache it left says nothing."""
    code = """
        import numpy as np
        from nss_gym import sim
        from nss_gym.envs import NSSSeatEnv
        env = NSSSeatEnv(episode_s=6.0)
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros(1, np.float32))
        sim.simulate(np.zeros((101, 4)), 5.0e5, sim.make_plant([75.0], [True]))
        print("stepped")
    """
    cache = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first, second = run(code, **cache), run(code, **cache)
    for r in (first, second):
        assert r.returncode == 0 and r.stdout.strip() == "stepped", r.stderr
    assert first.stderr.count(kernel.COMPILE_NOTICE) == 1
    assert kernel.COMPILE_NOTICE not in second.stderr


def test_backend_numpy_does_not_import_numba():
    r = run("""
        import sys, numpy as np
        from nss_gym.envs import NSSSeatEnv
        env = NSSSeatEnv(backend="numpy", episode_s=6.0)
        env.reset(seed=0)
        env.step(np.zeros(1, np.float32))
        print(sorted(m for m in sys.modules if m.split(".")[0] == "numba"))
    """)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stderr


@needs_numba
def test_numba_disable_jit_makes_auto_take_the_numpy_path():
    r = run(
        """
        import numpy as np
        from nss_gym import sim
        from nss_gym.envs import NSSSeatEnv
        env = NSSSeatEnv(episode_s=6.0)
        env.reset(seed=0)
        env.step(np.zeros(1, np.float32))
        assert not env._core.use_kernel
        from nss_gym import kernel
        assert kernel._COMPILED is None and not kernel.jit_enabled()
        print("numpy")
    """,
        NUMBA_DISABLE_JIT="1",
    )
    assert r.returncode == 0 and r.stdout.strip() == "numpy", r.stderr


@needs_numba
def test_a_corrupt_cache_is_recompiled(tmp_path):
    """A cached function whose index numba finds corrupt (an unpickling error where it loads it) is recompiled
    by kernel.call, with a warning; the cache it writes then loads cleanly."""
    (tmp_path / "tiny.py").write_text("import numba\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    code = "import tiny\nfrom nss_gym import kernel\nprint(kernel.call(tiny.f, 1))\n"
    first = run(code, **env)
    assert first.returncode == 0 and first.stdout.strip() == "2", first.stderr
    (index,) = (tmp_path / "cache").rglob("*.nbi")
    index.write_bytes(b"\xa9 not a pickle")
    broken = run(code, **env)
    assert broken.returncode == 0 and broken.stdout.strip() == "2", broken.stderr
    assert "numba's cache was unreadable (UnpicklingError); recompiled" in broken.stderr
    again = run(code, **env)
    assert again.returncode == 0 and "unreadable" not in again.stderr
    # an index that unpickles, to the wrong structure (numba itself would raise a TypeError in the dispatcher)
    import numba

    index.write_bytes(pickle.dumps(numba.__version__) + pickle.dumps(42))
    wrong = run(code, **env)
    assert wrong.returncode == 0 and wrong.stdout.strip() == "2", wrong.stderr
    assert "numba's cache was unreadable (index of the wrong structure: TypeError); recompiled" in wrong.stderr
    assert "unreadable" not in run(code, **env).stderr
