"""tools/mutation.py's own rules: a mutant file that a stopped mutmut left broken is removed (and
only such a file), the kill rate counts a "no tests" mutant as killed only where its run from
import failed, and that run sets the mutant before the import (a tiny package, no mutmut run)."""

import importlib.util
import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location("croprow_mutation_tool", ROOT / "tools" / "mutation.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


SOURCE = "import os\n\n\ndef f():\n    return 1\n\n\nclass C:\n    pass\n\n\ndef g():\n    return 2\n"


def _scratch(tmp_path, mutated: dict) -> Path:
    work = tmp_path / "work"
    (work / "croprow_ros1" / "perception").mkdir(parents=True)
    (work / "mutants" / "croprow_ros1" / "perception").mkdir(parents=True)
    for rel, text in mutated.items():
        (work / "croprow_ros1" / rel).write_text(SOURCE)
        (work / "mutants" / "croprow_ros1" / rel).write_text(text)
    return work


def test_a_broken_mutant_file_is_removed_and_a_whole_one_kept(tool, tmp_path):
    whole = ("from mutmut.mutation.trampoline import wrap_in_trampoline\n" + SOURCE
             + "\n\ndef x_f__mutmut_1():\n    return 2\n")
    work = _scratch(tmp_path, {
        "a.py": "",                                           # truncated by open(..., "w")
        "b.py": SOURCE.split("class C")[0],                   # cut short: C and g missing
        "perception/c.py": SOURCE[:-12],                      # cut inside g: not Python
        "perception/d.py": whole,                             # a whole mutated file
        "e.py": SOURCE,                                       # an unmutated copy
    })
    meta = work / "mutants" / "croprow_ros1" / "a.py.meta"
    meta.write_text("{}")
    removed = tool.repair_mutants(work)
    assert removed == ["croprow_ros1/a.py", "croprow_ros1/b.py", "croprow_ros1/perception/c.py"]
    mutants = work / "mutants" / "croprow_ros1"
    assert not (mutants / "a.py").exists() and not (mutants / "b.py").exists()
    assert (mutants / "perception" / "d.py").read_text() == whole
    assert (mutants / "e.py").read_text() == SOURCE
    assert meta.read_text() == "{}"                           # the results stay
    assert tool.repair_mutants(work) == []                    # nothing left to repair


def test_an_empty_source_file_may_have_an_empty_copy(tool, tmp_path):
    work = _scratch(tmp_path, {})
    (work / "croprow_ros1" / "__init__.py").write_text("")
    (work / "mutants" / "croprow_ros1" / "__init__.py").write_text("")
    assert tool.repair_mutants(work) == []


def test_the_kill_rate_counts_no_tests_mutants_only_where_the_run_from_import_failed(tool):
    counts = {"killed": 90, "timeout": 2, "segfault": 1, "survived": 5, "no tests": 4,
              "not checked": 7}
    # without a run from import the "no tests" are survivors; unchecked ones count nowhere
    assert tool.kill_rate(counts, {}) == (93, 102)
    from_import = {"m1": "killed", "m2": "timeout", "m3": "survived", "m4": "not run"}
    assert tool.kill_rate(counts, from_import) == (95, 102)
    line = tool.summary({"module": "scan", "killed": 95, "total": 102, "kill_rate": 95 / 102,
                         "counts": counts, "import_time": from_import})
    assert "95 /  102 killed = 93.1 %" in line
    assert '"no tests" run from import: 2 of 4 killed, counted above; 2 survivors' in line


MODULE = '''import os

_ACTIVE = os.environ.get("MUTANT_UNDER_TEST", "")


def _table():
    if _ACTIVE == "pkg.mod.x__table__mutmut_1":
        return [1, 2, 4]
    if _ACTIVE == "pkg.mod.x__table__mutmut_2":
        return (1, 2, 3)        # equivalent for the test
    if _ACTIVE == "pkg.mod.x__table__mutmut_3":
        raise TypeError("mutated at import")
    return [1, 2, 3]


TABLE = _table()
'''
TEST = '''from pkg.mod import TABLE


def test_table():
    assert list(TABLE) == [1, 2, 3]
'''


def test_no_tests_mutants_run_from_import_with_the_mutant_set_before_the_import(tool, tmp_path):
    work = tmp_path / "work"
    (work / "mutants" / "pkg").mkdir(parents=True)
    (work / "mutants" / "test").mkdir()
    (work / "mutants" / "pkg" / "__init__.py").write_text("")
    (work / "mutants" / "pkg" / "mod.py").write_text(MODULE)
    (work / "mutants" / "test" / "test_mod.py").write_text(TEST)
    env = {k: v for k, v in os.environ.items() if k != "MUTANT_UNDER_TEST"}
    env["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"          # a toy run: no plugins to load
    names = [f"pkg.mod.x__table__mutmut_{i}" for i in (1, 2, 3)]
    got = tool.run_from_import(work, names, ["test"], env, timeout=120)
    assert got == {names[0]: "killed", names[1]: "survived", names[2]: "killed"}
    # test files are taken fastest first from mutmut's stats where it has them
    (work / "mutants" / "test" / "test_slow.py").write_text(TEST)
    (work / "mutants" / "mutmut-stats.json").write_text(json.dumps({"duration_by_test": {
        "test/test_slow.py::test_table": 3.0, "test/test_mod.py::test_table": 0.1,
        "other/test_x.py::test_y": 0.0}}))
    assert tool._test_files_fastest_first(work, ["test"]) == ["test/test_mod.py",
                                                              "test/test_slow.py", "test"]
    # a file the stats do not know (added since) is run too
    assert tool._test_files_fastest_first(work, ["test/test_new.py", "test/test_mod.py"]) == [
        "test/test_mod.py", "test/test_new.py"]
    # a clean run that fails judges nothing
    (work / "mutants" / "test" / "test_mod.py").write_text(TEST.replace("[1, 2, 3]", "[0]"))
    with pytest.raises(SystemExit, match="clean run from import failed"):
        tool.run_from_import(work, names[:1], ["test"], env, timeout=120)
