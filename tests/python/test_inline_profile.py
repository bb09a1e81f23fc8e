"""bench/inline_profile.py reads callgrind's compressed per-instruction format correctly: the
self cost of each instruction of the matching functions, with relative and repeated positions,
compressed function names, and the inclusive cost of a call left out. Nothing is built or run.
Skipped where bench/ is absent (the tests run against an installed package)."""
import importlib.util
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "bench" / "inline_profile.py"


@pytest.fixture(scope="module")
def profile():
    if not SCRIPT.is_file():
        pytest.skip("bench/inline_profile.py not in this checkout")
    spec = importlib.util.spec_from_file_location("hsuv_bench_inline_profile", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CALLGRIND = """# callgrind format
version: 1
positions: instr line
events: Ir
summary: 1020

ob=(1) /bin/kernel
fl=(1) kernel.cpp
fn=(1) void step_group<Law, 5>(Group<Law, 5>&) [clone .avx2]
0x10 5 3
+4 * 2
cfn=(2) helper(double)
calls=7 0x100 9
+2 +1 1000
+2 -1 1
fn=(2) helper(double)
0x100 9 7
fn=(1)
0x30 12 4
+0 * 5
"""


def test_self_costs_per_instruction(profile, tmp_path):
    path = tmp_path / "cg.out"
    path.write_text(CALLGRIND)
    costs = profile.instruction_costs(str(path), r"step_group<.*avx2")
    # 0x16 is the call's inclusive cost (left out); 0x30 gets both of its lines
    assert dict(costs) == {0x10: 3, 0x14: 2, 0x18: 1, 0x30: 9}
    assert dict(profile.instruction_costs(str(path), r"^helper")) == {0x100: 7}
    assert not profile.instruction_costs(str(path), r"no_such_function")


def test_short_names_of_demangled_functions(profile):
    assert profile.short_name("hsuv::KinematicsT<hsuv::Batch<4> >::of_body(double const*)") == "KinematicsT::of_body"
    assert profile.short_name(
        "hsuv::LawOutputT<hsuv::Batch<4> > hsuv::AdaptiveBacksteppingSMC::law_of<5, hsuv::Batch<4> >(int)"
    ) == "AdaptiveBacksteppingSMC::law_of"
    assert profile.short_name(
        "void hsuv::(anonymous namespace)::evaluate<hsuv::AdaptiveBacksteppingSMC, 5, hsuv::Batch<4> >(int)"
    ) == "evaluate"
    assert profile.base_name("hsuv::Batch<4> hsuv::math::atan2<hsuv::Batch<4> >(hsuv::Batch<4>, hsuv::Batch<4>)") == "atan2"
    assert profile.short_name("hsuv::operator<(hsuv::Batch<4>, hsuv::Batch<4>)") == "operator"
