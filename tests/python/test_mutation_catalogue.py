"""The mutation catalogue (tools/mutations.toml) follows the code: every anchor occurs exactly
once in its file, so no mutation is silently skipped after a refactor (docs/testing.md, Mutation
check). Only the catalogue and the sources are read; nothing is built or run. Skipped where
tools/ is absent (the tests run against an installed package without the repository)."""
import importlib.util
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MUTATE = ROOT / "tools" / "mutate.py"
CATALOGUE = ROOT / "tools" / "mutations.toml"


@pytest.fixture(scope="module")
def mutate():
    if not (MUTATE.is_file() and CATALOGUE.is_file()):
        pytest.skip("tools/mutate.py or tools/mutations.toml not in this checkout")
    spec = importlib.util.spec_from_file_location("hsuv_tools_mutate", MUTATE)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError as e:  # Python < 3.11 without tomli
        pytest.skip(f"tools/mutate.py cannot be imported here: {e}")
    return module


def load(mutate, path=None):
    try:
        return mutate.load_catalogue(path) if path else mutate.load_catalogue()
    except SystemExit as e:  # the loader reports a malformed catalogue by SystemExit
        pytest.fail(f"tools/mutations.toml is malformed: {e}")


def test_every_anchor_matches_exactly_once(mutate):
    assert mutate.ROOT == ROOT
    _, muts = load(mutate)
    assert muts, "the catalogue lists no mutations"
    bad = mutate.check_anchors(muts, ROOT)
    lines = [f"{m['id']} ({m['file']}): " + ("no such file" if n < 0 else f"matches {n} times") + f": {m['find']!r}"
             for m, n in bad]
    assert not bad, "mutation anchors that do not occur exactly once (update tools/mutations.toml):\n" + "\n".join(
        lines)


def test_the_check_notices_missing_duplicated_and_misplaced_anchors(mutate, tmp_path):
    # The check itself can fail: a snippet found nowhere, one found twice and a file that is gone.
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "a.cpp").write_text("int x = 1;\nint y = 2;\nint y = 2;\n")
    catalogue = tmp_path / "mutations.toml"
    catalogue.write_text(
        '[area.a]\ngtest = "A.*"\n'
        + "".join(
            f'[[mutation]]\nid = "{i}"\narea = "a"\nfile = "{f}"\nfind = "{find}"\nreplace = "int z = 0;"\n'
            for i, f, find in [
                ("once", "src/a.cpp", "int x = 1;"),
                ("twice", "src/a.cpp", "int y = 2;"),
                ("nowhere", "src/a.cpp", "int w = 3;"),
                ("no-file", "src/b.cpp", "int x = 1;"),
            ]
        )
    )
    _, muts = load(mutate, catalogue)
    bad = {m["id"]: n for m, n in mutate.check_anchors(muts, tmp_path)}
    assert bad == {"twice": 2, "nowhere": 0, "no-file": -1}
