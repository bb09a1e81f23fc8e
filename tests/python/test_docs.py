"""The README's Python snippets run as written (the docs' own pages are covered in
test_scenarios.py and test_montecarlo.py)."""
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_readme_python_snippets_run(tmp_path, monkeypatch):
    readme = ROOT / "README.md"
    if not readme.is_file():
        pytest.skip("README.md not in this checkout")
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "the README has no python block"
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__readme__"}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md[python block {i}]", "exec"), ns)
    traj = ns["traj"]
    assert [e.name for e in traj.events][:3] == ["nose_reaches_surface", "cb_crosses_surface", "tail_leaves_surface"]
    assert ns["g3"] < 0.0


def test_readme_names_the_commands_ci_runs():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m pytest tests/python" in text
    assert "pytest tests/python" in ci
    assert "hsuv run paper-fig2 --plot fig2.png" in text
