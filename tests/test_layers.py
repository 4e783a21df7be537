"""One direction of dependence: params -> physics -> core -> env; the study, the fit, the policies above them.

Imports are read from the source (module level and inside functions alike: a lazy import is still a
dependence), so a cycle or an upward import fails here even where Python would get away with it.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("nss_gym", "agents")
#: what the env must not load: the paper's grids, their runner, the fit, the cluster client, and the policies
ABOVE_THE_ENV = ("nss_gym.study", "nss_gym.rollout", "nss_gym.calibrate", "nss_gym.ensemble", "nss_gym.cluster",
                 "nss_gym.figures", "agents")  # fmt: skip


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def imports_of(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The project modules ``name`` (at ``path``) imports, anywhere in its source."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                base = ".".join(up[: len(up) - node.level + 1] + ([base] if base else []))
            # `from pkg import sub` names the submodule where one exists, else pkg itself
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in known and t != name}
    return out


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


def test_the_import_reader_sees_relative_absolute_and_lazy_imports():
    g = graph()
    assert "nss_gym.sim" in g["nss_gym.envs.core"]  # from ..sim import (...)
    assert "nss_gym.kernel" in g["nss_gym.envs.core"]  # from .. import comfort, kernel, ...
    assert "agents.zoo" in g["agents.trained"]  # inside functions
    assert "nss_gym.isolator" in g["agents.base"]  # absolute


def test_no_import_cycle_in_the_package():
    g = graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for n in sorted(g[m]):
            if state.get(n) == 1:
                cycle = [*path[path.index(n) :], n]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        path.pop()
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m)


def test_nothing_under_envs_imports_the_study_the_fit_or_the_policies():
    g = graph()
    for m, deps in g.items():
        if m.startswith("nss_gym.envs"):
            bad = sorted(d for d in deps if d.startswith(ABOVE_THE_ENV))
            assert not bad, f"{m} imports {bad}"


def test_making_the_env_in_a_fresh_interpreter_loads_no_study_fit_or_policy_module():
    code = (
        "import json, sys\n"
        "import gymnasium as gym\n"
        "import nss_gym\n"
        "env = gym.make('NSSSeat-v0')\n"
        "env.reset(seed=0)\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    loaded = json.loads(res.stdout.strip().splitlines()[-1])
    assert "nss_gym.envs.core" in loaded and "nss_gym.members" in loaded
    bad = [m for m in loaded if m == "agents" or m.startswith(tuple(f"{a}." for a in ABOVE_THE_ENV) + ABOVE_THE_ENV)]
    assert not bad, f"making the env loaded {bad}"


def test_no_top_level_script_is_imported_by_anything():
    """eval.py, train.py and sweep.py are command lines over package modules: nothing imports them (the package,
    the tests, the benchmarks), and each is a parse-and-call of a few lines."""
    scripts = {p.stem for p in ROOT.glob("*.py")}
    assert scripts == {"eval", "train", "sweep"}
    files = [*modules().values(), *sorted((ROOT / "tests").glob("*.py")), *sorted((ROOT / "benchmarks").glob("*.py"))]
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import | ast.ImportFrom) and not getattr(node, "level", 0):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(m.split(".")[0] in scripts for m in mods), f"{path.name} imports a script: {mods}"
    for name in scripts:
        tree = ast.parse((ROOT / f"{name}.py").read_text())
        code = [n for n in tree.body if not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))]
        assert len(code) <= 3, f"{name}.py is more than imports and a call"


def code_map() -> dict[str, int]:
    """docs/model.md's code map: module -> its line's place, bottom first (modules on a line share it)."""
    import re

    text = (ROOT / "docs" / "model.md").read_text().split("## Code map", 1)[1]
    rank = {}
    for k, row in enumerate(line for line in text.splitlines() if line.startswith("| `")):
        first = row.split("|")[1]
        folder = ""
        for item in re.findall(r"`([^`]+\.py)`", first):
            folder = item.rpartition("/")[0] + "/" if "/" in item else folder
            path = ROOT / (item if "/" in item else folder + item)
            if path.is_file() and path.parent != ROOT:
                rank[module_name(path)] = k
    return rank


def test_the_code_map_lists_every_module_and_no_module_imports_one_drawn_above_it():
    g, rank = graph(), code_map()
    inits = {m for m, p in modules().items() if p.name == "__init__.py"}
    assert set(g) - inits <= set(rank), f"not on docs/model.md's code map: {sorted(set(g) - inits - set(rank))}"

    def through(m: str) -> set[str]:  # a package's __init__ stands for what it imports
        return set().union(*(through(d) for d in g[m])) if m in inits else {m}

    for m in sorted(set(g) - inits):
        for d in sorted(set().union(*(through(x) for x in g[m])) if g[m] else set()):
            assert rank[d] <= rank[m], f"{m} (line {rank[m]}) imports {d}, drawn above it (line {rank[d]})"
