"""The calibration's steps recover what they should (short runs; the full fit is `python -m nss_gym.calibrate`)."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from agents import controller_factory, get_policy
from nss_gym import calibrate, ensemble, study
from nss_gym.sim import PlantParams


def _target(params, cfg, known):
    r = study.run_road_study(
        controller_factory(get_policy("no-nss")), replace(cfg, road_scale=known), params, seats=("conventional",)
    )
    return {(c, int(m)): (v,) for c, m, v in zip(r["class"], r["mass_kg"], r["rms"], strict=True)}


def test_road_scale_step_recovers_a_known_amplitude():
    """Without guide friction the conventional seat is linear: one step gives s back to round-off; with it the
    fixed-point iteration converges to its tolerance."""
    cfg = study.StudyConfig(duration_s=12.0, discard_s=2.0)
    known = {"A": 0.7, "B": 1.3, "C": 0.55, "D": 1.2}  # D not so rough that the seat meets its end stops
    linear = replace(PlantParams(), isolator=replace(PlantParams().isolator, guide_friction_n=0.0))
    fitted = calibrate.fit_road_scales(linear, cfg, target=_target(linear, cfg, known), max_iter=2)
    for c, s in known.items():
        assert fitted[c] == pytest.approx(s, rel=1e-6)
    rough = replace(PlantParams(), isolator=replace(PlantParams().isolator, guide_friction_n=20.0))
    fitted = calibrate.fit_road_scales(rough, cfg, target=_target(rough, cfg, known))
    for c, s in known.items():
        assert fitted[c] == pytest.approx(s, rel=1e-3)


def test_nss_parameters_land_where_the_fit_says():
    iso = calibrate.with_nss(PlantParams().isolator, [5000.0, 7.0, 1e-4])
    assert iso.air_spring.structural_damping_n_per_m == 5000.0
    assert iso.guide_friction_n == 7.0
    assert iso.pla.friction_area_m2 == 1e-4
    np.testing.assert_array_equal(calibrate.theta_of(iso), [5000.0, 7.0, 1e-4])
    # the air-spring curve, and so the 75 kg optimum, is untouched
    assert iso.air_spring.volume_m3 == PlantParams().isolator.air_spring.volume_m3


def test_fit_bounds_are_physical():
    bounds = {n: b for n, b, *_ in calibrate.NSS_FIT}
    assert bounds["pla.friction_area_m2"][1] <= 0.1 * 1.8e-3  # Coulomb friction <= 10% of the PLA's force
    assert bounds["guide_friction_n"] == (0.0, 25.0)  # <= 4% of a 60 kg passenger's weight
    # the whole box is integrable by the 1 kHz RK4 step (else PlantParams refuses it)
    hi = [b[1] for _, b, *_ in calibrate.NSS_FIT]
    PlantParams(isolator=calibrate.with_nss(PlantParams().isolator, hi))
    c_s = np.array(bounds["air_spring.structural_damping_n_per_m"]) / (2 * math.pi * 1.7)
    np.testing.assert_allclose(c_s, [100.0, 1500.0], rtol=1e-3)  # bellows hysteresis .. 1.5x the seat damper
    lo, hi = calibrate.SEAT_X_RANGE_M
    assert np.isclose(hi - lo, 0.5)  # a driver 1.0-1.5 m behind the front axle


def test_the_shipped_defaults_are_inside_the_fit_bounds_and_are_member_0():
    theta = calibrate.theta_of(PlantParams().isolator)
    for (name, (lo, hi), *_), v in zip(calibrate.NSS_FIT, theta, strict=True):
        assert lo <= v <= hi, name
    nominal = ensemble.members()[0]
    assert nominal["seed_base"] == calibrate.CALIBRATION_SEED_BASE
    p, cfg = ensemble.member(0)
    np.testing.assert_allclose(calibrate.theta_of(p.isolator), theta, rtol=1e-4)
    assert p.mount.x_m == pytest.approx(PlantParams().mount.x_m, rel=1e-3)
    for c in "ABCD":
        assert cfg.road_scale[c] == pytest.approx(study.StudyConfig().road_scale[c], rel=1e-3)


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--seed-base", "-1"], "error: --seed-base must be >= 0, got -1"),
        (["--seeds", "0"], "error: --seeds must be within [1, 20], got 0"),
        (["--duration", "nan"], "error: --duration must be within [10, 600] s, got nan"),
        (["--seed-base", "x"], "error: argument --seed-base: invalid int value: 'x'"),
        # an output that cannot be written is refused before the fit (it was an IsADirectoryError after it)
        (["--json", "/tmp"], "error: --json /tmp is a folder: give the path of a file (say /tmp/results.json)"),
    ],
)
def test_calibrate_rejects_bad_arguments_naming_the_argument(argv, says, capsys):
    with pytest.raises(SystemExit) as e:
        calibrate.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith(says), err[-1]


def test_cross_validation_writes_the_documented_json(tmp_path, capsys):
    """A tiny fit (1 seed x 10 s, one iteration per fold): the JSON has every section the CLI documents."""
    out = tmp_path / "fit.json"
    argv = ["--duration", "10", "--seeds", "1", "--max-nfev", "1", "--cv", "--json", str(out), "--seed-base", "7"]
    assert calibrate.main(argv) == 0
    data = json.loads(out.read_text())
    for section in ("in_sample", "leave_mass_out"):
        assert set(data[section]) == {"t2", "t3"}
    assert set(data["leave_table_out"]) == {"t3_from_t2", "t2_from_t3"}
    for e in [*data["in_sample"].values(), *data["leave_table_out"].values(), *data["leave_mass_out"].values()]:
        assert 0 <= e["mean_pp"] <= e["max_pp"] < 100
    assert data["n_fitted"] == 8 and data["n_targets"] == 42 and data["seed_base"] == 7
    assert set(data["params"]) >= {name for name, *_ in calibrate.NSS_FIT} | {"mount.x_m", "road_scale.A"}
    assert "Cross-validation" in capsys.readouterr().out


def test_the_members_reader_names_the_seat_values_as_the_fit_does():
    """nss_gym.members (what the env reads, without the fitting code) names a member's seat values as the
    calibration writes them, in with_seat's order."""
    from nss_gym import members

    assert members.SEAT_KEYS == tuple(name for name, *_ in calibrate.NSS_FIT)
    assert members.seat_values(0) == tuple(float(members.members()[0]["params"][k]) for k in members.SEAT_KEYS)


class Stopped(Exception):
    pass


@pytest.fixture
def quick_fits(monkeypatch, tmp_path):
    """The ensemble command's file handling, with each fit replaced by a stub (the fit itself is tested above and
    takes minutes): a fit on base 3 stops the run (as a Ctrl-C or a kill would; an exception of its own here, so
    that a stub reached by mistake fails one test, not the session); the package's file is a copy in tmp_path."""
    shipped = tmp_path / "shipped.json"
    shipped.write_text('{"shipped": true}')
    monkeypatch.setattr(ensemble, "ENSEMBLE_FILE", shipped)

    class Obj:
        def evaluate(self, theta):
            return theta

    def fit(params, cfg, **kw):
        if cfg.base_seed == 3:
            raise Stopped
        return params, cfg, Obj(), cfg.base_seed

    monkeypatch.setattr(calibrate, "calibrate", fit)
    monkeypatch.setattr(calibrate, "fitted_values", lambda params, cfg: {"base": cfg.base_seed})
    monkeypatch.setattr(calibrate, "errors", lambda e: {"e": e})
    return shipped


def test_the_ensemble_command_leaves_the_package_alone_unless_asked(quick_fits, tmp_path, monkeypatch):
    """It wrote the package's ensemble file after every seed base, so an interrupted run left a partial ensemble
    there. Now: a named output at the end, members kept in OUT.partial.json as they come, the package's file
    replaced only with --replace-shipped, once, at the end."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(Stopped):
        ensemble.main(["--bases", "1", "2", "3", "--replace-shipped"])
    assert json.loads(quick_fits.read_text()) == {"shipped": True}  # untouched by the interrupted run
    assert not (tmp_path / "plant_ensemble.json").exists()
    kept = json.loads((tmp_path / "plant_ensemble.partial.json").read_text())
    assert [m["seed_base"] for m in kept["members"]] == [1, 2] and kept["partial"]
    assert ensemble.main(["--bases", "1", "2"]) == 0
    assert [m["seed_base"] for m in json.loads((tmp_path / "plant_ensemble.json").read_text())["members"]] == [1, 2]
    assert json.loads(quick_fits.read_text()) == {"shipped": True}
    assert not (tmp_path / "plant_ensemble.partial.json").exists()
    assert ensemble.main(["--bases", "4", "--overwrite", "--replace-shipped"]) == 0
    assert [m["seed_base"] for m in json.loads(quick_fits.read_text())["members"]] == [4]


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--out", "."], "is a folder"),
        (["--out", "exists.json"], "exists: give --overwrite"),
        (["--out", "shipped.json", "--overwrite"], "replacing it takes --replace-shipped"),
        (["--out", "exists.json/x.json"], "is a file, not a folder"),
    ],
)
def test_the_ensemble_command_checks_its_output_before_any_fit(argv, says, quick_fits, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "exists.json").write_text("mine")
    with pytest.raises(SystemExit) as e:
        ensemble.main(["--bases", "3", *argv])  # base 3's fit would raise Stopped: none is started
    assert e.value.code == 2 and says in capsys.readouterr().err
    assert (tmp_path / "exists.json").read_text() == "mine"


def test_the_validation_script_checks_its_output_before_simulating(tmp_path, capsys):
    """benchmarks/validate.py --json FOLDER: refused before its simulations (it failed after them)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "validate", Path(__file__).resolve().parents[1] / "benchmarks" / "validate.py"
    )
    validate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(validate)
    monkey = []
    validate.run = lambda *a, **k: monkey.append(a)  # a simulation reached would be recorded here
    with pytest.raises(SystemExit) as e:
        validate.main(["--bases", "2020", "--json", str(tmp_path)])
    assert e.value.code == 2 and "is a folder" in capsys.readouterr().err and not monkey


def test_the_objective_caches_per_plant_figures_not_time_traces():
    """least_squares tries a new guide friction at every step: cached traces grew --cv past 10 GB. The cache keeps
    the figures evaluate() needs; keep_runs runs the conventional seat again, with its traces, to the same rms."""
    cfg = study.StudyConfig(duration_s=6.0, discard_s=1.0, seeds=1)
    obj = calibrate.Objective(PlantParams(), cfg, verbose=False)
    theta = calibrate.theta_of(PlantParams().isolator)
    first = obj.evaluate(theta)
    ((_, road, bump),) = obj._conv.values()
    for cached in (road, bump):
        assert not set(cached) & set(calibrate.Objective.TRACE_KEYS)
        assert all(v.ndim == 1 for v in cached.values() if isinstance(v, np.ndarray))  # per plant, not x time
    full = obj.evaluate(theta, keep_runs=True)
    assert len(obj._conv) == 1 and full["conv_road"]["out"]["zs_m"].ndim == 2
    np.testing.assert_array_equal(full["conv_road"]["rms"], road["rms"])
    np.testing.assert_array_equal(full["ch2"], first["ch2"])


def test_a_study_of_the_other_seat_rides_the_same_roads_drawn_once():
    """run_road_study keeps its last road sets (read-only): the NSS seat's study after the conventional seat's, at the
    same road scales, rides the very roads drawn for it; another amplitude factor draws its own, equal to drawing
    that road directly."""
    from nss_gym import road

    p, cfg = PlantParams(), study.StudyConfig(duration_s=7.0)
    factory = controller_factory(get_policy("passive-optimum", p.isolator))
    conv = study.run_road_study(factory, cfg, p, classes="AB", masses=(75.0,), seats=("conventional",))
    nss = study.run_road_study(factory, cfg, p, classes="AB", masses=(75.0,), seats=("nss",))
    assert nss["roads"] is conv["roads"] and not conv["roads"].flags.writeable
    louder = replace(cfg, road_scale={**cfg.road_scale, "A": 1.5 * cfg.road_scale["A"]})
    other = study.run_road_study(factory, louder, p, classes="AB", masses=(75.0,), seats=("nss",))
    assert other["road_keys"] == conv["road_keys"] == [("A", 0), ("B", 0)]
    consts = road.iso8608_constants("A", louder.road_scale["A"])
    rng = np.random.default_rng((cfg.base_seed, 0, 0))
    direct = road.random_road("A", cfg.speeds_kmh["A"], 7.0, p.fs_hz, p.car.wheelbase_m, rng, constants=consts)
    np.testing.assert_array_equal(other["roads"][0], direct)
    np.testing.assert_array_equal(other["roads"][1], conv["roads"][1])
    assert not np.array_equal(other["roads"][0], conv["roads"][0])
