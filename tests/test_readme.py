"""The README's examples run as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def block(tag: str) -> str:
    m = re.search(rf"<!-- readme-test: {tag} -->\n```python\n(.*?)```", README.read_text(), re.S)
    assert m, f"README block {tag!r} not found"
    return m.group(1)


@pytest.mark.parametrize("tag", ["gym", "sb3"])
def test_readme_example_runs(tag):
    ns: dict = {}
    exec(compile(block(tag), f"README[{tag}]", "exec"), ns)
    if tag == "gym":
        assert ns["obs"].shape == (64, 6)
    else:
        assert ns["action"].shape == (8, 1)
