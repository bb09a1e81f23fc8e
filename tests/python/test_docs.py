"""Every fenced Python block of README.md and docs/*.md runs as written (the blocks of one page
in order, in one namespace). A block whose first line is ``# not run by the tests: <why>`` is
skipped (kept for the few that need long runs)."""
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SKIP_MARKER = "# not run by the tests:"
PAGES = ["README.md"] + sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))


def python_blocks(path: pathlib.Path) -> list:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), flags=re.S | re.M)


def run_page(page, tmp_path, monkeypatch) -> dict:
    path = ROOT / page
    if not path.is_file():
        pytest.skip(f"{page} not in this checkout")
    try:
        import matplotlib

        matplotlib.use("Agg")
    except ImportError:
        pass
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__docs__"}
    for i, code in enumerate(python_blocks(path)):
        if code.lstrip().startswith(SKIP_MARKER):
            continue
        exec(compile(code, f"{page}[python block {i}]", "exec"), ns)
    return ns


@pytest.mark.parametrize("page", PAGES)
def test_every_python_block_runs(page, tmp_path, monkeypatch):
    run_page(page, tmp_path, monkeypatch)


def test_pages_are_found_and_few_blocks_are_skipped():
    blocks = [b for page in PAGES for b in python_blocks(ROOT / page)]
    assert len(PAGES) >= 7 and len(blocks) >= 10
    assert sum(b.lstrip().startswith(SKIP_MARKER) for b in blocks) <= 2


def test_readme_python_snippets_give_the_documented_results(tmp_path, monkeypatch):
    ns = run_page("README.md", tmp_path, monkeypatch)
    traj = ns["traj"]
    assert [e.name for e in traj.events][:3] == ["nose_reaches_surface", "cb_crosses_surface", "tail_leaves_surface"]
    assert ns["g3"] < 0.0


def test_readme_names_the_commands_ci_runs():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m pytest tests/python" in text
    assert "pytest tests/python" in ci
    assert "hsuv run paper-fig2 --plot fig2.png" in text
