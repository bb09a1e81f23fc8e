"""The installed package: its version (one source, pyproject.toml), its type information
(py.typed, the stubs of hsuv._core) and the result columns that IDEs and dir() list."""
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import hsuv

ROOT = Path(__file__).resolve().parents[2]


def _pyproject_version() -> str:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    match = re.search(r'^version = "([^"]+)"$', text, flags=re.M)
    assert match, "pyproject.toml has no version line"
    return match.group(1)


def test_version_is_pyprojects():
    assert hsuv.__version__ == _pyproject_version() == metadata.version("hsuv")


def test_import_leaves_the_version_lookup_for_first_use():
    """`import hsuv` does not import importlib.metadata (about 20 ms); __version__ reads it then."""
    code = ("import sys, hsuv; before = 'importlib.metadata' in sys.modules; v = hsuv.__version__; "
            "print(before, 'importlib.metadata' in sys.modules, v, '__version__' in dir(hsuv))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["False", "True", _pyproject_version(), "True"]


def test_cli_version_prints_the_package_version():
    p = subprocess.run([sys.executable, "-m", "hsuv", "--version"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"hsuv {_pyproject_version()}"


def _package_file(*parts) -> Path:
    """A file of the imported hsuv package (an editable install spans two directories)."""
    found = [Path(p, *parts) for p in hsuv.__path__ if Path(p, *parts).is_file()]
    assert found, f"hsuv/{'/'.join(parts)} is not in the installed package ({hsuv.__path__})"
    return found[0]


def test_installed_package_has_type_information():
    assert _package_file("py.typed").read_text() == ""
    stubs = _package_file("_core", "__init__.pyi").read_text(encoding="utf-8")
    assert "class ScenarioConfig" in stubs and "def make_simulator" in stubs
    assert "def torpedo_533() -> hsuv._core.VehicleParams" in _package_file("_core", "presets.pyi").read_text()


def test_wheel_records_type_information_and_no_cpp_library():
    """In a regular (non-editable) install, the wheel's RECORD lists py.typed and the stubs, and
    nothing of the C++ library (its headers, the static library, the CMake package)."""
    files = [str(f) for f in (metadata.files("hsuv") or [])]
    if "hsuv/__init__.py" not in files:
        pytest.skip("editable install: the package files are the source tree's, not a wheel's")
    assert {"hsuv/py.typed", "hsuv/_core/__init__.pyi", "hsuv/_core/presets.pyi"} <= set(files)
    cpp = [f for f in files if f.endswith((".hpp", ".a", ".cmake"))]
    assert cpp == []


def test_declared_columns_are_the_logged_ones():
    """The column annotations on Trajectory (what type checkers and IDEs see) are exactly the
    columns of an open-loop run (declared first) and, with the closed-loop ones, of a closed-loop
    run; only the controller states are left to run time."""
    declared = [name for name, kind in hsuv.Trajectory.__annotations__.items() if kind == "np.ndarray"]
    open_loop = hsuv.simulate(hsuv.Model(), [20.0, 0.0, 0.0, 0.05, -20.0, 0.0], t_end=0.01)
    closed = hsuv.load_scenario("paper-fig2", ["simulation.t_end=0.01"]).run()
    controller_states = [c for c in closed.columns if c.startswith("phihat_")]
    assert controller_states
    assert declared[:len(open_loop.columns)] == list(open_loop.columns)
    assert sorted(declared) == sorted(set(closed.columns) - set(controller_states))


def test_dir_lists_the_columns():
    res = hsuv.load_scenario("paper-fig2", ["simulation.t_end=0.01"]).run()
    names = dir(res)
    assert set(res.columns) <= set(names)
    assert "metrics" in names and "to_csv" in names
    traj = hsuv.simulate(hsuv.Model(), [20.0, 0.0, 0.0, 0.05, -20.0, 0.0], t_end=0.01)
    assert "theta" in dir(traj) and "theta_c" not in dir(traj)
    with pytest.raises(AttributeError):
        traj.theta_c  # declared for closed-loop runs, absent here
