"""What the project saves and loads: nothing in a model folder runs code, an existing run is never overwritten
unasked, a kill never leaves half a file, Ctrl-C always saves, and --resume continues only its own run."""

import base64
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import trained
from agents import training as train
from nss_gym import evaluation as evaluate
from nss_gym import io

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--n-envs", "4", "--eval-episode-s", "6", "--no-progress"]
HP = ["--hyperparams", "n_steps:128", "batch_size:128", "env_kwargs:{action_mode: residual, episode_s: 6.0}"]


def tiny_argv(out, steps=1024, freq=512):
    every = ["--eval-freq", str(freq), "--checkpoint-freq", str(freq)]
    return ["--algo", "ppo", "--timesteps", str(steps), "--out", str(out), *TINY, *HP, *every]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("files") / "ppo"
    assert train.main(tiny_argv(out)) == 0
    return out


class Payload:
    """Unpickled, it creates ``marker``: the proof that loading ran code planted in a file."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def planted(marker: Path) -> bytes:
    return pickle.dumps(Payload(marker))


def rewrite_zip(src: Path, dst: Path, replace: dict[str, bytes]) -> None:
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as w:
        for name in z.namelist():
            w.writestr(name, replace.get(name, z.read(name)))


# -- 1. nothing in a model folder is unpickled ------------------------------------------------------------------


def test_pickles_planted_in_a_model_zips_data_do_not_run(run, tmp_path):
    """Every ``:serialized:`` entry of the zip's data carries a payload; loading rebuilds them all instead, and
    a payload under a name it cannot rebuild is refused, not unpickled."""
    marker = tmp_path / "ran"
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(run / "run.yml", folder / "run.yml")
    with zipfile.ZipFile(run / "best_model.zip") as z:
        data = json.loads(z.read("data"))
    blob = base64.b64encode(planted(marker)).decode()
    serialized = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    assert {"policy_class", "observation_space", "action_space", "lr_schedule"} <= set(serialized)
    for k in serialized:
        data[k][":serialized:"] = blob
    rewrite_zip(run / "best_model.zip", folder / "m.zip", {"data": json.dumps(data).encode()})
    pol = trained.TrainedPolicy(folder / "m.zip")
    assert pol.model.observation_space.shape == (6,) and not marker.exists()  # rebuilt from the readable part

    data["learning_rate_hook"] = {":type:": "<class 'function'>", ":serialized:": blob}
    rewrite_zip(run / "best_model.zip", folder / "m.zip", {"data": json.dumps(data).encode()})
    with pytest.raises(ValueError, match=r"learning_rate_hook\).*does not unpickle"):
        trained.TrainedPolicy(folder / "m.zip")
    assert not marker.exists()


def test_a_pickle_in_place_of_the_weights_does_not_run(run, tmp_path):
    marker = tmp_path / "ran"
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(run / "run.yml", folder / "run.yml")
    rewrite_zip(run / "best_model.zip", folder / "m.zip", {"policy.pth": planted(marker)})
    with pytest.raises(ValueError, match=r"does not load as a PPO model \(UnpicklingError"):
        trained.TrainedPolicy(folder / "m.zip")
    rewrite_zip(run / "best_model.zip", folder / "m.zip", {"policy.pth": b"\x00corrupt"})
    with pytest.raises(ValueError, match="does not load as a PPO model"):
        trained.TrainedPolicy(folder / "m.zip")
    assert not marker.exists()


def test_a_zip_entry_that_would_inflate_past_its_cap_is_refused_before_it_is_read(run, tmp_path, monkeypatch):
    """A crafted zip (its data entry inflating to 17 MiB, a few kB on disk; networks past the cap) is refused from
    the zip's directory, before any entry is inflated: it took 3.3 GB of memory before it was refused."""
    folder = tmp_path / "bomb"
    folder.mkdir()
    shutil.copy(run / "run.yml", folder / "run.yml")
    with (
        zipfile.ZipFile(run / "best_model.zip") as z,
        zipfile.ZipFile(folder / "m.zip", "w", zipfile.ZIP_DEFLATED) as w,
    ):
        for name in z.namelist():
            w.writestr(name, b" " * (trained.MAX_JSON_ENTRY_BYTES + 1) if name == "data" else z.read(name))
    assert (folder / "m.zip").stat().st_size < 200_000
    with pytest.raises(ValueError, match=r"entry 'data' would inflate to 16,777,217 bytes"):
        trained.TrainedPolicy(folder / "m.zip")
    monkeypatch.setattr(trained, "MAX_ENTRY_BYTES", 1000)  # below the networks' size: policy.pth is refused
    with pytest.raises(ValueError, match=r"entry '(policy|pytorch_variables|policy.optimizer)\S*' would inflate"):
        trained.TrainedPolicy(run / "best_model.zip")


def test_pickled_statistics_and_replay_buffers_are_read_only_when_asked(run, tmp_path):
    """An older run's layout -- a zip without statistics, X_vecnormalize.pkl and a .pkl replay buffer beside
    it -- with payloads in the pickles: refused with a pointer to --allow-pickle, and the payload never runs."""
    marker = tmp_path / "ran"
    folder = tmp_path / "old"
    (folder / "checkpoints").mkdir(parents=True)
    shutil.copy(run / "run.yml", folder / "run.yml")
    ckpt = folder / "checkpoints" / "rl_model_512_steps.zip"
    with zipfile.ZipFile(run / "best_model.zip") as z, zipfile.ZipFile(ckpt, "w") as w:
        for name in z.namelist():
            if name != trained.META:
                w.writestr(name, z.read(name))
    trained.vecnormalize_path(ckpt).write_bytes(planted(marker))
    trained.legacy_replay_buffer_path(ckpt).write_bytes(planted(marker))
    with pytest.raises(ValueError, match="allow-pickle"):
        trained.TrainedPolicy(ckpt)
    assert train.main(["--resume", str(ckpt), "--timesteps", "2048", *TINY]) == 2
    assert evaluate.main(["--policy", str(ckpt), "--quick", "--out", str(tmp_path / "e")]) == 2
    model = trained.load_model(run / "best_model.zip", trained.read_run(run / "best_model.zip"))
    model.replay_buffer = None  # a PPO stands in: the .pkl is refused before the buffer is looked at
    with pytest.raises(ValueError, match="allow-pickle"):
        trained.load_replay_buffer(model, trained.replay_buffer_path(ckpt))
    assert not marker.exists()


def test_a_run_file_with_python_tags_is_refused(run, tmp_path):
    marker = tmp_path / "ran"
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(run / "best_model.zip", folder / "m.zip")
    (folder / "run.yml").write_text(f"env_id: !!python/object/apply:builtins.open ['{marker}', 'w']\n")
    with pytest.raises(ValueError, match="not a readable YAML file"):
        trained.TrainedPolicy(folder / "m.zip")
    (folder / "run.yml").write_text("env_id: NSSSeat-v0\nalgo: ppo\nhyperparams: [1, 2]\n")
    with pytest.raises(ValueError, match="hyperparams must be a mapping"):
        trained.TrainedPolicy(folder / "m.zip")
    assert not marker.exists()


def test_the_shipped_agents_hold_no_pickle():
    for path in trained.PRETRAINED.values():
        assert not list(path.parent.glob("*.pkl")), path.parent
        meta = trained.model_meta(path)
        assert meta["vecnormalize"]["obs_rms"]["count"] > 0 and meta["env_kwargs"]
        trained.load_agent(path)  # allow_pickle is off by default


# -- 2. an existing run is not overwritten unasked ---------------------------------------------------------------


def digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_out_holding_a_run_is_refused_unless_overwrite(run, tmp_path, capsys):
    out = tmp_path / "again"
    shutil.copytree(run, out)
    before = digest(out)
    assert train.main(tiny_argv(out)) == 2
    assert "already holds a run" in capsys.readouterr().err and digest(out) == before
    foreign = tmp_path / "notes"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("mine")
    assert train.main([*tiny_argv(foreign), "--overwrite"]) == 2
    assert "holds no run.yml" in capsys.readouterr().err and (foreign / "thesis.tex").read_text() == "mine"
    (out / "checkpoints" / "rl_model_999999_steps.zip").write_bytes(b"an old checkpoint")
    assert train.main([*tiny_argv(out, steps=512), "--overwrite"]) == 0
    assert "deleted the run" in capsys.readouterr().err
    assert not (out / "checkpoints" / "rl_model_999999_steps.zip").exists()  # started clean: nothing of the old
    assert yaml.safe_load((out / "run.yml").read_text())["result"]["steps"] == 512


def test_overwrite_deletes_only_what_train_py_wrote(run, tmp_path, capsys):
    """A run folder that also holds the user's own files is refused by --overwrite, and nothing is deleted (it
    deleted the whole folder whenever a run.yml was in it)."""
    out = tmp_path / "mine"
    shutil.copytree(run, out)
    (out / "my_notes.txt").write_text("mine")
    (out / "checkpoints" / "keep.ckpt").write_bytes(b"mine too")
    before = digest(out)
    assert train.main([*tiny_argv(out), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "2 file(s) train.py did not write (checkpoints/keep.ckpt, my_notes.txt)" in err and digest(out) == before


def test_a_run_folder_in_use_is_refused_to_a_second_train_py(run, tmp_path, capsys):
    """While a run holds its folder's lock, a second run there -- --overwrite or --resume -- is refused, naming the
    holder, and touches nothing; once the lock is released the folder is free."""
    out = tmp_path / "busy"
    shutil.copytree(run, out)
    before = digest(out)
    holder = train.lock_folder(out)  # as the running train.py holds it
    try:
        assert train.main([*tiny_argv(out), "--overwrite"]) == 2
        assert f"in use by a running train.py (pid {os.getpid()})" in capsys.readouterr().err
        ckpt = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"))[-1]
        assert train.main(["--resume", str(ckpt), "--timesteps", "4096", "--no-progress"]) == 2
        assert "in use by a running train.py" in capsys.readouterr().err
        assert digest(out) == before
    finally:
        holder.close()
    assert train.main([*tiny_argv(out, steps=512), "--overwrite"]) == 0


# -- 3. no torn file ---------------------------------------------------------------------------------------------


def loads_all(folder: Path) -> list[str]:
    """Open every file of a run folder (TensorBoard's append-only event logs aside); the names of those opened."""
    seen = []
    for p in sorted(folder.rglob("*")):
        if not p.is_file() or "tb" in p.relative_to(folder).parts or p.name.endswith(io.TMP_SUFFIX):
            continue
        if p.name == train.LOCK_FILE:  # the folder's lock while a run writes there: empty but for its pid
            continue
        if p.suffix == ".zip":
            trained.load_agent(p)
        elif p.suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                [z[k] for k in z.files]
        elif p.suffix == ".yml":
            assert isinstance(trained.read_run_file(p), dict)
        elif p.suffix == ".csv":
            rows = p.read_text().splitlines()
            assert all(len(r.split(",")) == len(rows[0].split(",")) for r in rows)
        elif p.suffix == ".png":
            assert p.read_bytes()[-8:] == b"IEND\xaeB`\x82"
        else:
            raise AssertionError(f"an unexpected file {p}")
        seen.append(p.name)
    return seen


WRITER = """
import sys, numpy as np
from pathlib import Path
from agents import trained
from nss_gym import io
src, out = Path(sys.argv[1]), Path(sys.argv[2])
raw, meta = src.read_bytes(), trained.model_meta(src)
big = np.random.default_rng(0).normal(size=(200_000, 7))
i = 0
while True:
    i += 1
    trained.write_model_zip(raw, out / "best_model.zip", {**meta, "num_timesteps": i})
    io.write_text(out / "heldout.csv", "a,b\\n" + "1,2\\n" * i)
    with io.atomic_path(out / "buffer.npz") as tmp, tmp.open("wb") as fh:
        np.savez(fh, x=big * i)
    if i == 1:
        print("ready", flush=True)
"""


def test_files_survive_a_kill_at_any_moment(run, tmp_path):
    """A writer of the project's file kinds (model zip, CSV, arrays), SIGKILLed at 12 moments: every file left
    on disk loads whole, the run.yml beside it included."""
    out = tmp_path / "w"
    out.mkdir()
    shutil.copy(run / "run.yml", out / "run.yml")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    rng = np.random.default_rng(12)
    for delay in rng.uniform(0.0, 0.4, size=12):
        p = subprocess.Popen([sys.executable, "-c", WRITER, str(run / "best_model.zip"), str(out)], env=env,
                             stdout=subprocess.PIPE, cwd=ROOT)  # fmt: skip
        assert p.stdout.readline().strip() == b"ready"
        time.sleep(delay)
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
        assert {"best_model.zip", "heldout.csv", "buffer.npz"} <= set(loads_all(out))


def test_a_training_run_killed_mid_run_leaves_only_whole_files(tmp_path):
    """train.py saving every 256 steps, SIGKILLed at a random moment after its first checkpoint: every file
    it left loads (models with their statistics, run.yml, evaluations.npz, heldout.csv)."""
    out = tmp_path / "killed"
    argv = tiny_argv(out, steps=100_000, freq=256)
    p = subprocess.Popen([sys.executable, "train.py", *argv], cwd=ROOT, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not list((out / "checkpoints").glob("rl_model_*_steps.zip")) and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(np.random.default_rng().uniform(0.0, 3.0))
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    seen = loads_all(out)
    assert "run.yml" in seen and any(s.startswith("rl_model_") for s in seen)


# -- 4. Ctrl-C ---------------------------------------------------------------------------------------------------


def test_ctrl_c_twice_during_an_evaluation_still_saves_everything(tmp_path, monkeypatch):
    """Two SIGINTs arrive while the held-out judge runs: the evaluation finishes (its heldout.csv row is
    written), the run stops, a checkpoint is saved and run.yml gets its result; no KeyboardInterrupt escapes."""
    real = train.HeldOutComfort.change_from

    def interrupted_twice(self, wk_rms):
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
        return real(self, wk_rms)

    monkeypatch.setattr(train.HeldOutComfort, "change_from", interrupted_twice)
    before = signal.getsignal(signal.SIGINT)  # (SIG_IGN where the tests run in the background)
    out = tmp_path / "ctrl-c"
    assert train.main(tiny_argv(out, steps=4096)) == 130
    res = yaml.safe_load((out / "run.yml").read_text())["result"]
    assert res["interrupted"] and res["steps"] < 4096
    rows = np.atleast_1d(np.genfromtxt(out / "heldout.csv", delimiter=",", names=True))
    assert len(rows) == len(np.load(out / "evaluations.npz")["timesteps"]) == 1
    assert not Path(res["saved"]).is_absolute()  # within the run folder, which may move
    trained.load_agent(out / res["saved"])
    assert signal.getsignal(signal.SIGINT) == before  # the handler is given back


# -- 5. --resume continues its own run only ---------------------------------------------------------------------


def test_resume_refuses_a_run_with_other_env_arguments(run, tmp_path, capsys):
    ckpt = sorted((run / "checkpoints").glob("rl_model_*_steps.zip"))[0]
    changed = "env_kwargs:{action_mode: residual, episode_s: 6.0, sensor_noise: true}"
    assert train.main(["--resume", str(ckpt), "--timesteps", "4096", *TINY, "--hyperparams", changed]) == 2
    assert "--hyperparams env_kwargs" in capsys.readouterr().err

    other = tmp_path / "other"  # a run of another env, with this checkpoint moved into it
    (other / "checkpoints").mkdir(parents=True)
    doc = yaml.safe_load((run / "run.yml").read_text())
    doc["env_kwargs"] = {**doc["env_kwargs"], "weighted_obs": True}
    doc["hyperparams"]["env_kwargs"] = doc["env_kwargs"]
    (other / "run.yml").write_text(yaml.safe_dump(doc))
    shutil.copy(ckpt, other / "checkpoints" / ckpt.name)
    assert train.main(["--resume", str(other / "checkpoints" / ckpt.name), "--timesteps", "4096", *TINY]) == 2
    assert "was trained with env_kwargs" in capsys.readouterr().err

    assert train.main(["--resume", str(ckpt), "--out", str(other), "--timesteps", "4096", *TINY]) == 2
    assert f"{other / 'run.yml'} has env_kwargs" in capsys.readouterr().err
    assert "result" in yaml.safe_load((run / "run.yml").read_text())  # nothing was started in the run


# -- 14. eval.py's default folder --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "out"),
    [
        (["--policy", "passive-optimum"], "results/passive-optimum"),
        (["--policy", "passive-optimum", "--quick"], "results/passive-optimum-quick"),
        (["--policy", "ppo-pretrained"], "results/ppo-pretrained"),
        (["--policy", "runs/ppo/best_model.zip"], "results/ppo-best_model"),
    ],
)
def test_eval_writes_to_a_folder_of_its_policy(argv, out):
    assert evaluate.parse_args(argv).out == Path(out)


def test_eval_refuses_unwritable_outputs_before_simulating(tmp_path, capsys):
    f = tmp_path / "a-file"
    f.write_text("x")
    for argv, msg in (
        (["--out", str(f)], "is a file, not a folder"),
        (["--out", str(f / "sub")], "is not a writable folder"),
        (["--out", str(tmp_path / "o"), "--json", str(tmp_path)], "is a folder: give the path of a file"),
    ):
        with pytest.raises(SystemExit) as e:
            evaluate.parse_args(["--policy", "passive-optimum", *argv])
        assert e.value.code == 2 and msg in capsys.readouterr().err


# -- 13. every CLI failure is one line ---------------------------------------------------------------------------


def one_line_error(capsys, prog: str, needle: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{prog}: error:") and needle in err[0], err


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--hyperparams", "n_timesteps:0"], "n_timesteps must be a whole number within [1, 10000000000], got 0"),
        (["--hyperparams", "n_timesteps:-5"], "n_timesteps must be a whole number"),
        (["--hyperparams", "n_timesteps:abc"], "n_timesteps must be a whole number"),
        (["--hyperparams", "n_timesteps:1.5"], "n_timesteps must be a whole number"),
        (["--hyperparams", "n_envs:100000"], "n_envs must be a whole number within [1, 4096]"),
        (["--hyperparams", "n_envs:true"], "n_envs must be a whole number"),
        (["--hyperparams", "gamma:0.9", "--hyperparams", "gamma:0.8"], "--hyperparams gamma is given twice"),
        (["--hyperparams", "env_kwargs:{a: [}"], "is not a YAML value"),
    ],
)
def test_train_py_hyperparameter_errors_are_one_line(extra, needle, tmp_path, capsys):
    out = tmp_path / "x"
    assert train.main(["--algo", "ppo", "--out", str(out), "--no-progress", *extra]) == 2
    one_line_error(capsys, "train.py", needle)
    assert not out.exists()  # refused before anything was written


def test_repeated_hyperparams_flags_are_merged():
    args = train.parse_args(["--algo", "ppo", "--hyperparams", "gamma:0.9", "--hyperparams", "n_steps:64"])
    assert train.parse_overrides(args.hyperparams) == {"gamma": 0.9, "n_steps": 64}


def test_train_py_file_errors_are_one_line(run, tmp_path, capsys):
    bad = tmp_path / "bad.yml"
    bad.write_text("ppo:\n  NSSSeat-v0: {n_steps: [1, 2\n")
    assert train.main(["--algo", "ppo", "--hyperparams-file", str(bad), "--out", str(tmp_path / "a")]) == 2
    one_line_error(capsys, "train.py", "is not a readable YAML file")

    folder = tmp_path / "run"
    (folder / "checkpoints").mkdir(parents=True)
    ckpt = folder / "checkpoints" / "m.zip"
    shutil.copy(run / "best_model.zip", ckpt)
    (folder / "run.yml").write_text("env_id: NSSSeat-v0\nalgo: ppo\n")  # no hyperparams section
    assert train.main(["--resume", str(ckpt), "--timesteps", "4096", *TINY]) == 2
    one_line_error(capsys, "train.py", "has no hyperparams section")
    (folder / "run.yml").write_text("env_id: [NSSSeat-v0\n")
    assert train.main(["--resume", str(ckpt), "--timesteps", "4096", *TINY]) == 2
    one_line_error(capsys, "train.py", "is not a readable YAML file")

    shutil.copy(run / "run.yml", folder / "run.yml")
    rewrite_zip(run / "best_model.zip", ckpt, {"policy.pth": b"\x00corrupt"})
    assert train.main(["--init-from", str(ckpt), "--algo", "ppo", "--out", str(tmp_path / "b"), *TINY, *HP]) == 2
    one_line_error(capsys, "train.py", "does not load as a PPO model")

    f = tmp_path / "a-file"
    f.write_text("x")
    assert train.main(tiny_argv(f / "sub")) == 2
    one_line_error(capsys, "train.py", "is not a writable folder")
    assert train.main(tiny_argv(f)) == 2
    one_line_error(capsys, "train.py", "is a file, not a folder")


def test_eval_py_file_errors_are_one_line(run, tmp_path, capsys):
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(run / "run.yml", folder / "run.yml")
    rewrite_zip(run / "best_model.zip", folder / "m.zip", {"policy.pth": b"\x00corrupt"})
    assert evaluate.main(["--policy", str(folder / "m.zip"), "--quick", "--out", str(tmp_path / "e")]) == 2
    one_line_error(capsys, "eval.py", "does not load as a PPO model")
    shutil.copy(run / "best_model.zip", folder / "m.zip")
    (folder / "run.yml").write_text("{{{")
    assert evaluate.main(["--policy", str(folder / "m.zip"), "--quick", "--out", str(tmp_path / "e")]) == 2
    one_line_error(capsys, "eval.py", "is not a readable YAML file")
    (folder / "run.yml").write_text("- a list\n")
    assert evaluate.main(["--policy", str(folder / "m.zip"), "--quick", "--out", str(tmp_path / "e")]) == 2
    one_line_error(capsys, "eval.py", "is not a train.py run file")
    assert not (tmp_path / "e").exists()


#: every command line over a malformed input: (module whose main() the command runs, arguments, the error's words)
MALFORMED = [
    ("agents.training", ["--algo", "ppo", "--hyperparams", "gamma:2.5"], "gamma must be a number within (0, 1]"),
    ("agents.training", ["--algo", "ppo", "--timesteps", "0"], "--timesteps must be within"),
    ("agents.training", ["--resume", "nothere.zip"], "no model file at nothere.zip"),
    ("agents.training", ["--algo", "ppo", "--hyperparams-file", "nothere.yml"], "no hyperparameter file"),
    ("agents.training", ["--algo", "ppo", "--out", "afile"], "is a file, not a folder"),
    ("nss_gym.evaluation", ["--policy", "nothere.zip"], "no model file at nothere.zip"),
    ("nss_gym.evaluation", ["--policy", "no-nss", "--seeds", "0"], "--seeds must be within"),
    ("nss_gym.evaluation", ["--policy", "no-nss", "--json", "."], "is a folder: give the path of a file"),
    ("nss_gym.evaluation", ["--policy", "no-nss", "--duration", "nan"], "--duration must be within"),
    ("agents.sweeping", ["--algo", "ppo", "--samples", "0"], "--samples must be within"),
    ("agents.sweeping", ["--algo", "ppo", "--space", "nothere.yml"], "no hyperparameter file"),
    ("nss_gym.calibrate", ["--seeds", "0"], "--seeds must be within"),
    ("nss_gym.calibrate", ["--json", "."], "is a folder: give the path of a file"),
    ("nss_gym.ensemble", ["--bases", "-1"], "--bases must be distinct integers >= 0"),
    ("nss_gym.ensemble", ["--out", "."], "is a folder: give the path of a file"),
    ("nss_gym.optimum", ["--mass", "5"], "mass_kg must be within [40, 150] kg"),
    ("nss_gym.optimum", ["--plot", "afile"], "--plot afile is a file, not a folder"),
    ("nss_gym.figures", ["out.png", "x=nothere.json"], "cannot read nothere.json"),
    ("nss_gym.figures", ["out.png", "nolabel"], "a run is LABEL=PATH"),
    ("agents.trained", ["nothere.zip", "dest"], "no model file at nothere.zip"),
    ("agents.trained", ["nothere.zip", "afile"], "afile is a file"),
    ("agents.zoo", ["eval-env-kwargs", "nosuch"], "invalid choice: 'nosuch'"),
]


@pytest.mark.parametrize(("module", "argv", "needle"), MALFORMED, ids=lambda x: str(x))
def test_every_cli_refuses_malformed_input_in_one_line_and_touches_no_file(module, argv, needle, tmp_path, capsys,
                                                                           monkeypatch):  # fmt: skip
    """Exit 2 and the error on one line (after argparse's usage lines, for its own errors), never a traceback;
    the folder it ran in is as it was, byte for byte."""
    import importlib

    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("a user's file")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    main = importlib.import_module(module).main
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert rc == 2 and lines and "error:" in lines[-1] and needle in lines[-1], lines
    assert all(line.startswith(("usage:", " ")) for line in lines[:-1]), lines  # only argparse's usage above it
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert sorted(tmp_path.rglob("*")) == sorted(before)  # no folder made either
