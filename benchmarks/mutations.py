"""Does the suite catch a wrong model? One-line mutations of the code, each run against the tests that guard it.

    python benchmarks/mutations.py                 # every mutation: a table of which test killed it, or SURVIVED
    python benchmarks/mutations.py --list          # the mutations and the tests each runs
    python benchmarks/mutations.py NAME [NAME ...] # chosen ones (names as --list prints them)
    python benchmarks/mutations.py --markdown      # the table as docs/testing.md shows it

Each mutation replaces exact text (found exactly once, else the script says so and stops: the code moved) in a
scratch copy of the working tree (tracked and new files), runs ``pytest -x`` on its tests there, and puts the
text back. First the union of all the tests runs on the unmutated copy: a mutation counts as killed only if the
same tests pass without it. A mutation whose first failure is a regression alarm (a stored run of this code, in
tests/golden/) runs again without the alarms, to name the check of the model's meaning that catches it, if any.
Where a mutation has a twin in the compiled kernel, both are mutated (so the kernel-against-reference check
cannot be what kills it), unless its name says "reference only". The scratch copy compiles the numba kernel
again when kernel.py changes (about 20 s a time). About 15 min.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the tests of the model (physics, core, env), the ones a mutation of it must fail
MODEL_TESTS = (
    "tests/test_tables.py",
    "tests/test_observations.py",
    "tests/test_sim.py",
    "tests/test_kernel.py",
    "tests/test_env.py",
    "tests/test_comfort.py",
    "tests/test_isolator.py",
    "tests/test_pneumatics.py",
    "tests/test_params.py",
    "tests/test_vehicle.py",
    "tests/test_road.py",
)


@dataclass(frozen=True)
class Mutation:
    name: str
    #: (file, exact text, replacement): each text must occur exactly once in its file
    edits: tuple[tuple[str, str, str], ...]
    tests: tuple[str, ...] = MODEL_TESTS


MUTATIONS = (
    Mutation(
        "conventional seat damping 1000 -> 800 N s/m",
        (("nss_gym/params.py", "damping_n_s_per_m: float = 1000.0", "damping_n_s_per_m: float = 800.0"),),
    ),
    Mutation(
        "seat and floor accelerations swapped in the observation",
        (
            (
                "nss_gym/sim.py",
                "np.asarray(seat_acc_m_s2, dtype=float),\n            np.asarray(floor_acc_m_s2, dtype=float),",
                "np.asarray(floor_acc_m_s2, dtype=float),\n            np.asarray(seat_acc_m_s2, dtype=float),",
            ),
            (
                "nss_gym/kernel.py",
                "vals[2] = out4[2]\n    vals[3] = out4[3]",
                "vals[2] = out4[3]\n    vals[3] = out4[2]",
            ),
        ),
    ),
    Mutation(
        "guide friction's sign flipped (pushes along the motion)",
        (
            (
                "nss_gym/isolator.py",
                "return -params.guide_friction_n * pn.smooth_sign(",
                "return params.guide_friction_n * pn.smooth_sign(",
            ),
            (  # both seats' (_guide_and_stops: every plant's force ends there)
                "nss_gym/kernel.py",
                "    f -= guide * sgn_v\n",
                "    f += guide * sgn_v\n",
            ),
        ),
    ),
    Mutation(
        "no valve lag (the PLA pressure jumps to its command)",
        (("nss_gym/envs/config.py", "return 1.0 - math.exp(-dt_s / time_constant_s)", "return 1.0"),),
    ),
    Mutation(
        "a Wk corner moved (f4 12.5 -> 16 Hz)",
        (("nss_gym/comfort.py", '"f3": 12.5, "f4": 12.5', '"f3": 12.5, "f4": 16.0'),),
    ),
    Mutation(
        "no passive-twin subtraction in the reward",
        (
            (
                "nss_gym/envs/reference.py",
                "comfort_cost = (sq - twin[0] if self.twin is not None else sq) / n_sub",
                "comfort_cost = sq / n_sub",
            ),
            (
                "nss_gym/kernel.py",
                "comfort = (sq - twin[0, i] if cfg[C_TWIN] != 0.0 else sq) / n_sub",
                "comfort = sq / n_sub",
            ),
        ),
    ),
    Mutation(
        "the penalties not charged against the twin's (penalty_baseline ignored)",
        (
            ("nss_gym/envs/reference.py", "stop_cost = stop_cost - twin[2]", "stop_cost = stop_cost"),
            ("nss_gym/kernel.py", "stop = stop - twin[2, i]", "stop = stop"),
        ),
        ("tests/test_env.py",),
    ),
    Mutation(
        "episodes truncated one step early",
        (
            (
                "nss_gym/envs/config.py",
                "return round(self.episode_s * self.control_hz)",
                "return round(self.episode_s * self.control_hz) - 1",
            ),
        ),
    ),
    Mutation(
        "midpoint integrator in place of RK4, reference only",
        (("nss_gym/sim.py", "x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)", "x = x + h * k2"),),
        ("tests/test_sim.py",),
    ),
    Mutation(
        "midpoint integrator in place of RK4, both backends",
        (
            ("nss_gym/sim.py", "x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)", "x = x + h * k2"),
            (
                "nss_gym/kernel.py",
                "rows[:n] = x0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)",
                "rows[:n] = x0 + h * k2",
            ),
        ),
    ),
    Mutation(
        "end-stop cost per step in contact, not per sample",
        (
            (
                "nss_gym/envs/reference.py",
                "stop_cost = cfg.end_stop_penalty * contact / n_sub",
                "stop_cost = cfg.end_stop_penalty * (contact > 0)",
            ),
            (
                "nss_gym/kernel.py",
                "stop = cfg[C_STOP_PENALTY] * contact / n_sub",
                "stop = cfg[C_STOP_PENALTY] * (1.0 if contact > 0 else 0.0)",
            ),
        ),
    ),
    Mutation(
        "PLA pressure observed as gauge, not absolute",
        (
            (
                "nss_gym/sim.py",
                "np.asarray(pla_pressure_pa, dtype=float) / 1e5,",
                "(np.asarray(pla_pressure_pa, dtype=float) - 1.01325e5) / 1e5,",
            ),
            (
                "nss_gym/kernel.py",
                "vals[4] = pressure_pa / 1e5",
                "vals[4] = (pressure_pa - 1.01325e5) / 1e5",
            ),
        ),
    ),
    Mutation(
        "NSS seat damping (fitted eps_s) 6640 -> 5000 N/m",
        (
            (
                "nss_gym/params.py",
                "structural_damping_n_per_m: float = 6640.08",
                "structural_damping_n_per_m: float = 5000.0",
            ),
        ),
    ),
    Mutation(
        "rear wheels on the front wheels' profile (no wheelbase delay)",
        (("nss_gym/road.py", "out[:, 2:] = tracks[:, :n_steps].T", "out[:, 2:] = out[:, :2]"),),
    ),
    Mutation(
        "end stops at +-45 mm, not +-40 mm",
        (("nss_gym/params.py", "travel_limit_m: float = 0.040", "travel_limit_m: float = 0.045"),),
    ),
)


def tracked_files() -> list[str]:
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    return [f for f in out.splitlines() if (ROOT / f).is_file()]


def scratch_copy() -> Path:
    dest = Path(tempfile.mkdtemp(prefix="nss-mutations-"))
    for f in tracked_files():
        (dest / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, dest / f)
    return dest


#: pytest's -k for the checks that are not regression alarms (a stored run of this code, tests/golden/): a
#: mutation they catch is caught by a check of what the model must do, not only by "something changed"
NOT_ALARMS = "not regression_alarm"


def run_tests(where: Path, tests, timeout_s: float = 1800, select: str | None = None) -> tuple[int, str, float]:
    """pytest -x on ``tests`` in the copy ``where`` (which its interpreter imports first); ``select``: its -k."""
    env = {**os.environ, "PYTHONPATH": str(where), "HYPOTHESIS_PROFILE": os.environ.get("HYPOTHESIS_PROFILE", "nss")}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    if select:
        cmd += ["-k", select]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=where, env=env, capture_output=True, text=True, timeout=timeout_s)
    return res.returncode, res.stdout + res.stderr, time.perf_counter() - t0


def as_code(text: str) -> str:
    return f"`{text}`" if text.startswith("tests/") else text


def first_failure(output: str) -> str:
    for line in output.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line.split(" ", 1)[1].split(" - ")[0]
    return "?"


def apply(where: Path, m: Mutation) -> dict[Path, str]:
    """Apply ``m``'s edits in the copy; return the files' original texts."""
    saved: dict[Path, str] = {}
    for rel, old, new in m.edits:
        path = where / rel
        current = path.read_text()
        saved.setdefault(path, current)
        if current.count(old) != 1:
            raise SystemExit(f"mutation {m.name!r}: {rel} holds its text {current.count(old)} times, not once")
        path.write_text(current.replace(old, new))
    return saved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", help="mutations to run (default: all)")
    ap.add_argument("--list", action="store_true", help="list the mutations and their tests")
    ap.add_argument("--markdown", action="store_true", help="print the table as markdown")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the tests")
    args = ap.parse_args(argv)
    by_name = {m.name: m for m in MUTATIONS}
    unknown = [n for n in args.names if n not in by_name]
    if unknown:
        ap.error(f"unknown mutation {unknown[0]!r}; --list shows them")
    chosen = [by_name[n] for n in args.names] or list(MUTATIONS)
    if args.list:
        for m in chosen:
            print(f"{m.name}\n    " + "\n    ".join(f"{f}: {o!r} -> {n!r}" for f, o, n in m.edits))
            print(f"    tests: {' '.join(m.tests)}")
        return 0
    where = scratch_copy()
    try:
        for m in chosen:  # every text is there once, before anything runs
            for path, text in apply(where, m).items():
                path.write_text(text)
        if not args.no_baseline:
            union = sorted({t for m in chosen for t in m.tests})
            rc, out, dt = run_tests(where, union)
            print(f"unmutated: rc {rc} in {dt:.0f} s ({len(union)} test files)", flush=True)
            if rc != 0:
                print(out[-3000:])
                print("the tests fail without a mutation: nothing below would mean anything")
                return 1
        rows = []
        for m in chosen:
            saved = apply(where, m)
            try:
                rc, out, dt = run_tests(where, m.tests)
                # killed by an alarm only? then which check of the model's meaning, if any, kills it too
                alarm = rc == 1 and "regression_alarm" in first_failure(out)
                rc2, out2, dt2 = run_tests(where, m.tests, select=NOT_ALARMS) if alarm else (rc, out, 0.0)
            finally:
                for path, text in saved.items():
                    path.write_text(text)
            verdict = "SURVIVED" if rc == 0 else ("killed" if rc == 1 else f"error (rc {rc})")
            killer = first_failure(out) if rc == 1 else ("" if rc == 0 else out.strip().splitlines()[-1][:120])
            other = first_failure(out2) if rc2 == 1 else ("none: only the regression alarms" if alarm else "")
            rows.append((m.name, verdict, killer, other, dt + dt2))
            print(f"{verdict:>9}  {dt + dt2:6.0f} s  {m.name}  {killer}  | without alarms: {other}", flush=True)
    finally:
        shutil.rmtree(where, ignore_errors=True)
    survivors = [r for r in rows if r[1] != "killed"]
    if args.markdown:
        print("\n| mutation | result | first test to fail | first to fail among the other checks | s |")
        print("|---|---|---|---|---|")
        for name, verdict, killer, other, dt in rows:
            print(f"| {name} | {verdict} | {as_code(killer)} | {as_code(other)} | {dt:.0f} |")
    print(f"\n{len(rows) - len(survivors)} of {len(rows)} mutations killed; survived: {[r[0] for r in survivors]}")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
