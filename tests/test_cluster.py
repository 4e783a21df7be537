"""Ray as a client (the [cluster] extra): addresses, sweep.py's pieces, sweep.py on a real local Ray (a sweep that
completes, is killed and resumes), and the bad input sweep.py and eval.py --ray refuse before any work. eval.py
--ray against the serial run: tests/test_eval.py (it reuses that file's serial run)."""

import contextlib
import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import sweeping as sweep
from agents import training as train
from nss_gym import cluster

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("ray.tune")


def run(script: str, *args: str, cwd: Path, timeout: float = 600.0) -> subprocess.CompletedProcess:
    """``python SCRIPT ARGS`` in a fresh process, as a user runs it."""
    return subprocess.run(
        [sys.executable, str(ROOT / script), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout
    )


def free_port() -> int:
    """A port on this machine that nothing listens on (bound, then let go)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


# --- addresses --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("address", ["localhost", "host:port", "ray://:10001", "h:0", "h:70000", ""])
def test_a_malformed_address_is_refused(address):
    with pytest.raises(cluster.ClusterError, match="not a Ray address"):
        cluster.parse_address(address)


@pytest.mark.parametrize("address", [None, "auto", "10.0.0.1:6379", "ray://head:10001", "[::1]:6379"])
def test_addresses_ray_takes(address):
    target = cluster.parse_address(address)
    assert (target is None) == (address in (None, "auto"))


def test_an_unreachable_head_is_refused_at_once():
    port = free_port()
    t0 = time.perf_counter()
    with pytest.raises(cluster.ClusterError, match=f"nothing answers at 127.0.0.1:{port}"):
        cluster.check_address(f"127.0.0.1:{port}")
    assert time.perf_counter() - t0 < cluster.CONNECT_TIMEOUT_S + 1.0


class Listener:
    """A TCP server on 127.0.0.1 that answers each connection with ``reply`` (bytes, or None: nothing) and keeps it
    open until the client closes it."""

    def __init__(self, reply: bytes | None):
        import threading

        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.reply = reply
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            with conn:
                conn.recv(64)
                if self.reply is not None:
                    conn.sendall(self.reply)
                conn.settimeout(10.0)
                try:
                    conn.recv(64)  # until the client closes
                except OSError:
                    pass

    def close(self):
        self.sock.close()


# what an HTTP/1.1 server answers to HTTP/2's preface, and a gRPC server's first frame (an empty SETTINGS frame)
HTTP1_REPLY = b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n"
GRPC_REPLY = bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


@pytest.mark.parametrize(("reply", "match"), [(HTTP1_REPLY, "are not HTTP/2's SETTINGS"), (None, "no HTTP/2 answer")])
def test_a_port_of_something_else_than_a_ray_head_is_refused_within_the_probe_time(reply, match):
    """Ray would retry for minutes at a port that accepts connections but is not its GCS (a web server, say)."""
    server = Listener(reply)
    try:
        t0 = time.perf_counter()
        expected = f"127.0.0.1:{server.port} answers, but not as a Ray head.*{match}"
        with pytest.raises(cluster.ClusterError, match=expected):
            cluster.check_address(f"127.0.0.1:{server.port}", timeout_s=1.0)
        assert time.perf_counter() - t0 < 2.0
    finally:
        server.close()


def test_a_server_that_answers_as_grpc_does_passes_the_probe():
    server = Listener(GRPC_REPLY)
    try:
        cluster.check_address(f"127.0.0.1:{server.port}", timeout_s=1.0)
        cluster.check_address(f"ray://127.0.0.1:{server.port}", timeout_s=1.0)
    finally:
        server.close()


def test_auto_is_refused_when_the_cluster_it_would_join_is_gone(tmp_path, monkeypatch):
    """A `ray start` cluster killed without `ray stop` leaves its address behind; Ray would wait for it."""
    monkeypatch.setenv("RAY_TMPDIR", str(tmp_path))
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    cluster.check_address("auto")  # nothing left behind: Ray's own answer (no cluster) comes at once
    port = free_port()
    (tmp_path / "ray").mkdir()
    (tmp_path / "ray" / "ray_current_cluster").write_text(f"127.0.0.1:{port}\n")
    with pytest.raises(cluster.ClusterError, match=f"last joined \\(127.0.0.1:{port}, .*does not answer"):
        cluster.check_address("auto")


# --- the sweep's pieces -----------------------------------------------------------------------------------------


def test_iqm_is_the_mean_of_the_middle_half():
    assert sweep.iqm([1.0, 2.0, 3.0, 4.0]) == pytest.approx(2.5)
    assert sweep.iqm([0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 100.0]) == pytest.approx(1.0)  # the tails do not count
    assert sweep.iqm([-3.0, -5.0]) == pytest.approx(-4.0)  # two seeds: nothing is trimmed
    from scipy.stats import trim_mean

    x = np.random.default_rng(3).normal(size=11)
    assert sweep.iqm(x) == pytest.approx(trim_mean(x, 0.25), rel=1e-12)  # rliable's IQM is scipy's trim_mean


def test_the_bootstrap_interval_holds_the_iqm_and_closes_on_agreeing_seeds():
    x = np.array([-12.0, -9.5, -11.0, -4.0, -10.2])
    lo, hi = sweep.bootstrap_iqm(x)
    assert lo <= sweep.iqm(x) <= hi and lo < hi
    assert x.min() <= lo and hi <= x.max()
    assert sweep.bootstrap_iqm([-7.0, -7.0, -7.0]) == (-7.0, -7.0)


def test_summarise_groups_seeds_and_ranks_configurations():
    trials = [
        {"config": {"gamma": 0.9, sweep.TRIAL_INDEX: 0}, "change_pct": -5.0},
        {"config": {"gamma": 0.9, sweep.TRIAL_INDEX: 1}, "change_pct": -7.0},
        {"config": {"gamma": 0.95, sweep.TRIAL_INDEX: 1}, "change_pct": None},
        {"config": {"gamma": 0.95, sweep.TRIAL_INDEX: 0}, "change_pct": -9.0},
    ]
    rows = sweep.summarise(trials, seed0=10)
    assert [r["config"] for r in rows] == [{"gamma": 0.95}, {"gamma": 0.9}]  # -9 beats -6
    assert rows[0]["seeds"] == [10, 11] and rows[0]["finished"] == 1 and rows[0]["change_pct"] == [-9.0, None]
    assert rows[1]["iqm_pct"] == pytest.approx(-6.0) and rows[1]["mean_pct"] == pytest.approx(-6.0)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ({"uniform": [1.0]}, r"takes \[LOW, HIGH\]"),
        ({"uniform": [0.9, 0.1]}, "LOW < HIGH"),
        ({"loguniform": [0.0, 1.0]}, "0 < LOW"),
        ({"randint": [1.5, 4]}, "whole numbers"),
        ({"choice": []}, "non-empty list"),
        ({"uniform": ["a", 1.0]}, "finite number"),
    ],
)
def test_a_malformed_distribution_is_refused(value, match):
    with pytest.raises(sweep.UsageError, match=match):
        sweep.parse_distribution("gamma", value, "--space f.yml")


def test_a_mapping_that_is_no_distribution_is_a_fixed_value():
    assert sweep.parse_distribution("normalize", {"norm_obs": True}, "x") == ("fixed", {"norm_obs": True})


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_shipped_spaces_name_hyperparameters_of_their_algorithm(algo):
    path = ROOT / "agents" / "hyperparams" / f"{algo}_search.yml"
    space = sweep.read_space(path, algo)
    base = train.load_hyperparams(train.HYPERPARAMS[algo], algo, "NSSSeat-v0")
    sweep.check_space(space, base, algo, path)  # raises if a name is not one
    assert sweep.tune_space(space)


def test_a_trial_is_train_py_with_its_configuration_and_seed():
    """What a trial passes train.py reads back as the configuration (numpy's numbers too), with seed = first + index."""
    settings = {"algo": "sac", "seed": 7, "hyperparams_file": "/x/sac.yml", "eval_episode_s": 6.0,
                "timesteps": 4096, "n_envs": None, "eval_freq": 512}  # fmt: skip
    config = {"learning_rate": np.float64(3.1e-4), "batch_size": np.int64(256), "policy_kwargs": "dict(net_arch=[8])",
              sweep.TRIAL_INDEX: 2}  # fmt: skip
    args = train.parse_args([*sweep.trial_argv(settings, config), "--out", "/tmp/r"])
    assert args.algo == "sac" and args.seed == 9 and args.timesteps == 4096 and args.eval_freq == 512
    assert args.n_envs is None and str(args.hyperparams_file) == "/x/sac.yml"
    assert args.threads == 1  # Ray books --cpus-per-trial for a trial, not train.py's default of every core
    assert train.parse_overrides(args.hyperparams) == {
        "learning_rate": 3.1e-4, "batch_size": 256, "policy_kwargs": "dict(net_arch=[8])"}  # fmt: skip


def test_the_best_configuration_is_a_file_train_py_takes(tmp_path):
    path = sweep.best_hyperparams(train.HYPERPARAMS["ppo"], {"gamma": 0.93, "n_epochs": 10}, tmp_path / "best.yml")
    hp = train.load_hyperparams(path, "ppo", "NSSSeat-v0")
    shipped = train.load_hyperparams(train.HYPERPARAMS["ppo"], "ppo", "NSSSeat-v0")
    assert hp == {**shipped, "gamma": 0.93, "n_epochs": 10}  # deploy_env_kwargs kept, in its own section
    assert "deploy_env_kwargs" not in yaml.safe_load(path.read_text())["NSSSeat-v0"]


# --- bad input: one line, before any trial ----------------------------------------------------------------------


def space_file(tmp_path: Path, body: dict) -> Path:
    path = tmp_path / "space.yml"
    path.write_text(yaml.safe_dump({"NSSSeat-v0": body}))
    return path


def sweep_main(capsys, *args: str) -> tuple[int, str]:
    """sweep.py's main in this process (what its command line runs): its exit code and what it printed to stderr."""
    try:
        rc = sweep.main(list(args))
    except SystemExit as e:  # argparse's usage errors
        rc = e.code
    return rc, capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--samples", "0"], "--samples must be within"),
        (["--seeds", "0"], "--seeds must be within"),
        (["--address", "nohost"], "not a Ray address"),
        (["--cpus-per-trial", "0"], "--cpus-per-trial must be within"),
        (["--name", "a/b"], "--name must be a folder name"),
    ],
)
def test_sweep_refuses_bad_flags(tmp_path, capsys, args, match):
    rc, err = sweep_main(capsys, "--algo", "ppo", "--storage", str(tmp_path), *args)
    assert rc == 2 and match in err.splitlines()[-1], err
    assert not any(tmp_path.iterdir())  # nothing written


def test_sweep_refuses_an_unknown_hyperparameter_and_an_unreachable_head(tmp_path, capsys):
    import ray

    bad = space_file(tmp_path, {"learning_rat": {"loguniform": [1e-5, 1e-3]}})
    rc, err = sweep_main(capsys, "--algo", "ppo", "--space", str(bad), "--storage", str(tmp_path / "s"))
    assert rc == 2 and "unknown hyperparameters for PPO: ['learning_rat']" in one_line(err)
    good = space_file(tmp_path, {"gamma": {"uniform": [0.8, 0.99]}})
    port = free_port()
    rc, err = sweep_main(capsys, "--algo", "ppo", "--space", str(good), "--address", f"127.0.0.1:{port}",
                         "--storage", str(tmp_path / "s"))  # fmt: skip
    assert rc == 2 and f"nothing answers at 127.0.0.1:{port}" in one_line(err)
    assert not (tmp_path / "s").exists() and not ray.is_initialized()


def test_sweep_refuses_a_folder_of_another_sweep_or_of_something_else(tmp_path, capsys):
    good = space_file(tmp_path, {"gamma": {"uniform": [0.8, 0.99]}})
    folder = tmp_path / "s" / "ppo"
    folder.mkdir(parents=True)
    (folder / "notes.txt").write_text("mine")
    args = ["--algo", "ppo", "--space", str(good), "--storage", str(tmp_path / "s")]
    rc, err = sweep_main(capsys, *args)
    assert rc == 2 and f"holds no {sweep.SWEEP_FILE}" in one_line(err)
    (folder / sweep.SWEEP_FILE).write_text(yaml.safe_dump({"algo": "ppo", "samples": 99}))
    rc, err = sweep_main(capsys, *args)
    assert rc == 2 and "holds another sweep (it differs in samples" in one_line(err)
    assert (folder / "notes.txt").read_text() == "mine"
    # --overwrite deletes only a sweep's own files: a folder holding others is refused (it was deleted whole)
    (folder / "runs" / "t1").mkdir(parents=True)
    (folder / "runs" / "t1" / "run.yml").write_text("a trial's")
    (folder / "runs" / "t1" / "draft.tex").write_text("mine too")
    rc, err = sweep_main(capsys, *args, "--overwrite")
    assert rc == 2 and "holds 2 file(s) sweep.py did not write (notes.txt, runs/t1/draft.tex)" in one_line(err)
    assert (folder / "notes.txt").read_text() == "mine" and (folder / "runs" / "t1" / "draft.tex").is_file()


def test_eval_refuses_an_unreachable_head(tmp_path, capsys):
    from nss_gym import evaluation as nss_eval

    port = free_port()
    argv = ["--policy", "passive-optimum", "--quick", "--ray", f"127.0.0.1:{port}", "--out", str(tmp_path / "o")]
    assert nss_eval.main(argv) == 2
    assert f"--ray 127.0.0.1:{port}: nothing answers" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_without_ray_both_commands_say_how_to_install_it(tmp_path, capsys, monkeypatch):
    """A Ray that does not import (the base install): one line naming the extra, nothing written."""
    from nss_gym import evaluation as nss_eval

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    rc, err = sweep_main(capsys, "--algo", "ppo", "--storage", str(tmp_path / "o"))
    assert rc == 2 and cluster.INSTALL_HINT in one_line(err), err
    assert nss_eval.main(["--policy", "passive-optimum", "--quick", "--ray", "--out", str(tmp_path / "o")]) == 2
    assert cluster.INSTALL_HINT in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


# --- on a real local Ray ----------------------------------------------------------------------------------------


def test_a_trial_restored_from_its_final_checkpoint_reports_it_and_ends(tmp_path, monkeypatch):
    """The driver can die after a trial's last evaluation was checkpointed but before Tune saw the trial end:
    restored, the trial reports that evaluation again and trains no further (train.py --resume would refuse a run
    that already has its steps). Tune's session calls are stood in for here; the sweep test above is real."""
    import shutil

    from ray import tune

    reports, kept = [], tmp_path / "kept"
    restored = [None]

    class Context:
        def get_trial_id(self):
            return "t0"

    def report(metrics, checkpoint=None):
        reports.append(dict(metrics))
        if checkpoint is not None:  # Tune copies it to storage before report returns; so does this
            shutil.rmtree(kept, ignore_errors=True)
            shutil.copytree(checkpoint.path, kept)

    monkeypatch.setattr(tune, "get_context", lambda: Context())
    monkeypatch.setattr(tune, "get_checkpoint", lambda: restored[0])
    monkeypatch.setattr(tune, "report", report)
    settings = {"algo": "ppo", "seed": 0, "hyperparams_file": str(train.HYPERPARAMS["ppo"]), "eval_episode_s": 6.0,
                "timesteps": 512, "n_envs": 2, "eval_freq": 256, "storage": str(tmp_path)}  # fmt: skip
    config = {"n_steps": 128, "batch_size": 128, "n_epochs": 1, sweep.TRIAL_INDEX: 0}
    sweep.run_trial(config, settings)
    assert [r["timesteps"] for r in reports] == [256, 512]
    csv = (tmp_path / "runs" / "t0" / "heldout.csv").read_text()
    restored[0] = tune.Checkpoint.from_directory(str(kept))
    sweep.run_trial(config, settings)
    assert reports[2:] == [reports[1]]  # the final evaluation once more, and nothing trained
    assert (tmp_path / "runs" / "t0" / "heldout.csv").read_text() == csv


SWEEP_SPACE = {
    "n_steps": 64,
    "batch_size": 128,
    "n_epochs": 2,
    "learning_rate": {"loguniform": [1e-4, 1e-3]},
}


#: Each trial's steps: enough that the sweep is still running a few seconds after its first checkpoint (at 1024,
#: with the env's faster kernel, a sweep could end before the kill test's check)
SWEEP_TIMESTEPS = 4096


def sweep_args(tmp_path: Path) -> list[str]:
    space = space_file(tmp_path, SWEEP_SPACE)
    return ["--algo", "ppo", "--samples", "2", "--seeds", "2", "--space", str(space),
            "--timesteps", str(SWEEP_TIMESTEPS), "--n-envs", "4", "--eval-freq", "512", "--eval-episode-s", "6",
            "--max-concurrent", "2", "--storage", str(tmp_path / "sweeps"), "--name", "t"]  # fmt: skip


def checkpoints(folder: Path) -> list[Path]:
    return sorted(folder.glob("experiment/*/checkpoint_*"))


def tune_recorded_every_run(folder: Path) -> bool:
    """Tune's newest experiment state names every trial that has a run folder (the trial ids), and its newest
    search-generator state has counted as many trials as that experiment state holds. Tune writes the two one
    after the other and copies them into the experiment folder as it goes: killed between them, the resumed
    sweep's generator believes fewer trials were made and makes one more (5 run folders, now and then, with the
    first check alone). The generator's state is Tune's own cloudpickle, in this test's own folder."""
    import ray.cloudpickle

    def newest(pattern):
        found = sorted((folder / "experiment").glob(pattern), key=lambda p: p.stat().st_mtime)
        return found[-1] if found else None

    runs = [p.name for p in (folder / "runs").iterdir()] if (folder / "runs").is_dir() else []
    state, generator = newest("experiment_state-*.json"), newest("search_gen_state-*.json")
    try:
        text = state.read_text() if state else ""
        trials = len(json.loads(text)["trial_data"]) if text else -1
        counter = ray.cloudpickle.loads(generator.read_bytes())["counter"] if generator else -2
    except (OSError, ValueError, KeyError, EOFError, pickle.UnpicklingError):  # replaced while read
        return False
    return bool(runs) and all(name in text for name in runs) and trials == counter


def process_tree(pid: int) -> set[int]:
    """``pid`` and every process descended from it (Linux /proc), whatever their process group: the local Ray
    that sweep.py starts runs its workers in sessions of their own, out of reach of ``os.killpg``."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()  # after "pid (comm)": state, ppid, ...
        except OSError:  # ended meanwhile
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    tree, todo = set(), [pid]
    while todo:
        p = todo.pop()
        if p not in tree:
            tree.add(p)
            todo.extend(children.get(p, []))
    return tree


def signal_tree(pids: set[int], sig) -> None:
    for p in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(p, sig)


def kill_tree(pid: int) -> None:
    """SIGKILL ``pid`` and its descendants (stopped first, so that none starts another meanwhile)."""
    signal_tree(stop_tree(pid), signal.SIGKILL)


def stop_tree(pid: int) -> set[int]:
    """SIGSTOP ``pid`` and its descendants until no new one appears (a stopped process starts none)."""
    stopped: set[int] = set()
    while new := process_tree(pid) - stopped:
        signal_tree(new, signal.SIGSTOP)
        stopped |= new
    return stopped


def sweep_until_a_checkpoint(tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    """sweep.py on sweep_args, in a session of its own, once a trial has checkpointed; and the sweep's folder.
    Killed (with its local Ray) if no checkpoint comes while it runs."""
    folder = tmp_path / "sweeps" / "t"
    cmd = [sys.executable, str(ROOT / "sweep.py"), *sweep_args(tmp_path)]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 300
    while not checkpoints(folder) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    if not checkpoints(folder) or proc.poll() is not None:
        if proc.poll() is None:
            kill_tree(proc.pid)
        _, err = proc.communicate(timeout=60)
        pytest.fail(f"no checkpoint while the sweep ran (rc {proc.returncode}): {err[-2000:]}")
    return proc, folder


def test_ctrl_c_on_a_sweep_says_the_same_command_resumes_it(tmp_path):
    """Ctrl-C (SIGINT to the terminal's process group) once a trial has checkpointed: rc 130 and the command that
    resumes the sweep, not "2 of 2 trials failed"; no table of a sweep that has not ended."""
    proc, folder = sweep_until_a_checkpoint(tmp_path)
    try:
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            kill_tree(proc.pid)
            proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-3000:]
    assert "the same command resumes it" in err and "sweep.py --algo ppo --samples 2" in err
    assert "trials failed" not in err and not (folder / "table.csv").exists()


def test_a_sweep_is_killed_resumes_and_writes_its_table(tmp_path):
    """2 samples x 2 seeds of a short PPO on a local Ray: the driver is killed once a trial has checkpointed; the
    same command resumes the sweep (that trial from its checkpoint), which then writes its table and best file."""
    proc, folder = sweep_until_a_checkpoint(tmp_path)
    deadline = time.monotonic() + 300
    try:
        time.sleep(2.0)  # let Tune save its experiment state with the trial's checkpoint in it
        # and kill once that state lists every trial that has a run folder: a trial started in the last moment,
        # before Tune recorded it, is not resumed but replaced by a new one (its folder stays), which this test
        # does not count on (it made the test fail now and then: 5 run folders). The check runs with the driver
        # and every process of its Ray stopped (SIGSTOP), and all of them are killed together, so that no trial
        # can start or write between the check and the kill. Stopping and killing the driver's process group
        # alone left Ray's workers running (sessions of their own): one created a trial's run folder a second
        # after the driver's kill, after the check had passed (5 run folders in a CI run)
        stopped: set[int] = set()
        while proc.poll() is None and time.monotonic() < deadline:
            stopped = stop_tree(proc.pid)
            if tune_recorded_every_run(folder):
                break
            signal_tree(stopped, signal.SIGCONT)
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        signal_tree(stopped, signal.SIGKILL)  # the driver and the local Ray it started, as a crash would
    finally:
        if proc.poll() is None:
            kill_tree(proc.pid)
        proc.communicate(timeout=60)
    assert not (folder / "table.csv").exists()
    before = {p.name for p in (folder / "runs").iterdir()}

    res = run("sweep.py", *sweep_args(tmp_path), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "resuming the sweep" in res.stderr
    runs = {p.name for p in (folder / "runs").iterdir()}
    assert before <= runs and len(runs) == 4  # the same trials went on, and no more than 2 x 2 ran
    assert list((folder / "runs").glob("*/checkpoints/sweep_*_steps.zip")), "no trial went on from its checkpoint"
    for r in (folder / "runs").iterdir():  # every trial ran to its end: the final evaluation is in its csv
        last = (r / "heldout.csv").read_text().splitlines()[-1]
        assert int(last.split(",")[0]) == SWEEP_TIMESTEPS, r

    rows = json.loads((folder / "table.json").read_text())
    assert len(rows) == 2 and all(r["finished"] == 2 and len(r["seeds"]) == 2 for r in rows)
    assert rows[0]["iqm_pct"] <= rows[1]["iqm_pct"]
    assert rows[0]["ci95_pct"][0] <= rows[0]["iqm_pct"] <= rows[0]["ci95_pct"][1]
    table = (folder / "table.csv").read_text().splitlines()
    assert len(table) == 3 and "iqm_pct" in table[0]
    best = train.load_hyperparams(folder / "best_hyperparams.yml", "ppo", "NSSSeat-v0")
    assert best["learning_rate"] == pytest.approx(rows[0]["config"]["learning_rate"]) and best["n_steps"] == 64
