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


def test_readme_records_a_video(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the block writes videos/ where it runs
    exec(compile(block("video"), "README[video]", "exec"), {})
    assert (tmp_path / "videos" / "rl-video-episode-0.mp4").stat().st_size > 0


ROOT = README.parent
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
#: the Python examples of docs/ (tag -> page): a user's evaluation and training from Python, run as written
DOC_BLOCKS = {"evaluation": "eval.md", "study": "eval.md", "training": "training.md"}


@pytest.mark.parametrize("tag", list(DOC_BLOCKS))
def test_a_docs_example_runs_as_written(tag, tmp_path, monkeypatch):
    text = (ROOT / "docs" / DOC_BLOCKS[tag]).read_text()
    m = re.search(rf"<!-- doc-test: {tag} -->\n```python\n(.*?)```", text, re.S)
    assert m, f"docs/{DOC_BLOCKS[tag]}: block {tag!r} not found"
    monkeypatch.chdir(tmp_path)  # the examples write results/ and runs/ where they run
    ns: dict = {}
    exec(compile(m.group(1), f"docs[{tag}]", "exec"), ns)
    if tag == "evaluation":
        assert (tmp_path / "results" / "po" / "results.json").is_file()
    elif tag == "study":
        assert ns["change_pct"].shape == (12,) and (ns["change_pct"] < 0).all()
    else:
        assert ns["summary"]["steps"] >= 1024 and (tmp_path / "runs" / "ppo-tiny" / "final_model.zip").is_file()


def links(text: str) -> list[str]:
    """Relative link and image targets of a markdown page (no URLs, no in-page anchors)."""
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    return [t.split("#")[0] for t in targets if not re.match(r"[a-z]+://|#|mailto:", t)]


def commands(text: str) -> list[str]:
    """What ``python FILE.py`` and ``python -m MODULE`` name, wherever a page writes them."""
    return re.findall(r"python3? (-m [\w.]+|[\w./-]+\.py)", text)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_link_and_command_of_a_page_exists_in_the_repository(page):
    import importlib.util

    text = page.read_text()
    for target in links(text):
        path = (page.parent / target).resolve()
        assert path.is_relative_to(ROOT), f"{page.name} links outside the repository: {target}"
        assert path.exists(), f"{page.name} links to a missing {target}"
    for cmd in commands(text):
        if cmd.startswith("-m "):
            module = cmd[3:]
            assert importlib.util.find_spec(module) is not None, f"{page.name}: no module {module}"
        else:
            assert (ROOT / cmd).is_file(), f"{page.name}: no script {cmd}"
    assert "shared/" not in text, f"{page.name} refers to the team's shared folder"
