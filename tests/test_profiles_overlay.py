"""One file per experiment: the ``profiles:`` overlay, the ``<profile>/<name>`` names, and
the shipped files against the three files per experiment they replaced."""

import json
import os
from dataclasses import replace
from pathlib import Path

import pytest

from bench import spec
from bench.engine.plan import build
from bench.spec.experiment import PACKAGED_EXPERIMENTS
from tests.conftest import lqr_exp

FORMER = Path(__file__).with_name("fixtures") / "experiment_files.json"
"""The 135 files of ``bench/experiments/{smoke,quick,paper}/`` as they were read (YAML ->
mapping) when they became one file each."""
AMOD = Path(os.environ.get("AMOD_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"
                           / "amod"))


def overlaid(**profiles):
    data = lqr_exp(grid={"seed": [0]}, profiles=profiles)
    del data["profile"]
    return data


def test_the_profile_picks_its_overlay_and_merges_it_key_by_key(write_exp):
    path = write_exp(overlaid(
        quick={"grid": {"seed": [0, 1, 2]}, "methods": {"linear-bc": {"demo_noise": 0.1}}},
        paper={"tasks": {"lqr": {"steps": 20}}}))
    smoke, quick, paper = (spec.load(path, profile=p) for p in ("smoke", "quick", "paper"))
    assert smoke.profile == "smoke" and smoke.seeds == [0]
    assert quick.seeds == [0, 1, 2] and paper.seeds == [0]
    # a mapping merges: n_demos stays beside the overlay's demo_noise, steps beside n and m
    assert quick.methods["linear-bc"] == {"n_demos": 1, "demo_noise": 0.1}
    assert list(quick.methods) == ["mpc-oracle", "linear-bc", "random-search"]
    assert paper.tasks["lqr"] == {"n": 3, "m": 1, "steps": 20}
    assert smoke.tasks["lqr"]["steps"] == 10
    assert "profiles" not in quick.as_dict()
    # the saved form re-loads to the same experiment
    again = spec.validate(quick.as_dict(), path)
    assert again.cells() == quick.cells()


def test_a_list_is_replaced_not_merged(write_exp):
    data = overlaid(quick={"grid": {"lqr.noise": [0.3]}})
    data["grid"]["lqr.noise"] = [0.0, 0.1]
    quick = spec.load(write_exp(data), profile="quick")
    assert quick.grid["lqr.noise"] == [0.3]


def test_the_profile_comes_from_the_argument_then_the_name_then_the_file(write_exp):
    assert spec.load("quick/av-main").profile == "quick"
    assert spec.load("av-main").profile == "smoke"
    assert spec.load("quick/av-main", profile="paper").profile == "paper"
    assert spec.load("quick/av-main", profile="paper").seeds == list(range(10))
    data = overlaid(quick={"grid": {"seed": [4, 5]}})
    data["profile"] = "quick"
    assert spec.load(write_exp(data)).seeds == [4, 5]


def test_set_overrides_apply_after_the_overlay(write_exp):
    path = write_exp(overlaid(quick={"grid": {"seed": [0, 1, 2]}}))
    exp = spec.load(path, profile="quick", overrides=["grid.seed=[7]"])
    assert exp.seeds == [7]


@pytest.mark.parametrize(("profiles", "field", "reason"), [
    ({"fast": {}}, "profiles.fast", "unknown profile 'fast'"),
    ({"quick": [1]}, "profiles.quick", "expected a mapping"),
    ({"quick": {"name": "other"}}, "profiles.quick.name", "a field of the whole file"),
    ({"quick": {"profile": "paper"}}, "profiles.quick.profile", "a field of the whole file"),
    ({"quick": {"grids": {}}}, "profiles.quick.grids", "unknown field"),
])
def test_a_bad_overlay_names_its_field(write_exp, profiles, field, reason):
    with pytest.raises(spec.SpecError) as err:
        spec.load(write_exp(overlaid(**profiles)), profile="quick")
    assert err.value.field == field and reason in err.value.reason


def test_profiles_must_be_a_mapping(write_exp):
    data = lqr_exp(profiles=["quick"])
    with pytest.raises(spec.SpecError) as err:
        spec.load(write_exp(data))
    assert err.value.field == "profiles"


ADDED_SINCE = {"scim-presets"}
"""Experiments written as one file from the start, after the 135 files became 45."""

EDITED_SINCE = {
    "av-cvxpy": {"report"},  # oracle shares and the learned-against-cvxpy comparison
    "scim-cvxpy": {"report"},
}
"""Top-level fields deliberately changed in a file after it replaced its three: compared
no more against the former files (cells and stage keys still are)."""

THINNED_SINCE = {
    # SCIP's fit at m = 20 took 1136 s on seed 0 (m = 10: 271 s) and over 2160 s on seeds 1
    # and 2, near the fits' 3000 s wall-clock cap; m = 50's ran past 18 min unfinished
    "quick/inverse-scaling-m": ("planted.m",),
    # SCIP's fit at K = 5 took 2100 s on seed 0 beside a grid (K = 2: 258 s), 70% of the cap
    "quick/inverse-scaling-k": ("bilevel-learned.K",),
    # SCIP's fit at K = 8 on SCIM explored 97 of its 20000 nodes in the 3000 s cap; at K = 1
    # it returned its alternating warm start. Then big-M's fits at K = 5 and 8 reached the
    # 3000 s cap on seed 1 (seed 0: 1096 and 1025 s)
    "quick/scim-relu-count": ("bilevel-learned.solver", "bilevel-learned.K"),
    # the big-M MILP at 20 nodes was still running after 1988 and 1599 s at K = 5 and 8 on
    # AV's seed 0 (K = 3: 332 s): five seeds of those cells would be over 4.9 CPU-h
    "quick/av-relu-count": ("bilevel-learned.K",),
}
"""Profiles whose grid lost values of some axes after the former files, a budget decided on
a measured cost: their cells and stage keys are a subset of the former ones."""

REBUDGETED_SINCE = {
    # the big-M MILP at the profile's 20000 nodes ran 1549 s unfinished at K = 2 on AV's seed
    # 0, half the fits' 3000 s wall-clock cap; 20 nodes, as in av-inverse-solver
    "quick/av-relu-count": ("bilevel-learned", "fit_nodes", 20),
}
"""Profiles that set one solver budget of one method after the former files, decided on a
measured cost: the same grid and cells but that parameter (of them a subset where the
profile is thinned too), and the other methods' stages with the same keys."""


def test_one_file_per_shipped_experiment():
    files = sorted(PACKAGED_EXPERIMENTS.glob("*.yaml"))
    former = json.loads(FORMER.read_text())
    assert {f.stem for f in files} == {key.split("/")[1] for key in former} | ADDED_SINCE
    assert not [p for p in PACKAGED_EXPERIMENTS.iterdir() if p.is_dir()]


def test_every_profile_expands_to_the_file_it_replaced_cell_for_cell_and_key_for_key(
        monkeypatch):
    if AMOD.is_dir():
        monkeypatch.setenv("AMOD_DATA", str(AMOD))
    former = json.loads(FORMER.read_text())
    assert len(former) == 3 * (len(list(PACKAGED_EXPERIMENTS.glob("*.yaml"))) - len(ADDED_SINCE))
    checked = 0
    for key, raw in former.items():
        profile, name = key.split("/")
        if name == "av-cities" and not AMOD.is_dir():
            continue  # its grid points read the public city files
        before = spec.validate(raw, f"{key}.yaml")
        after = spec.load(key)
        assert after.profile == before.profile == profile, key
        edited = EDITED_SINCE.get(name, set())
        assert edited <= {"report", "description"}, f"{key}: {edited} can move cells or keys"
        now, then = after.as_dict(), before.as_dict()
        for field in edited:  # an entry whose edit is gone is stale
            assert now.get(field) != then.get(field), (key, field)
        ignored = edited | ({"grid"} if key in THINNED_SINCE else set()) \
            | ({"methods"} if key in REBUDGETED_SINCE else set())
        assert json.dumps({k: v for k, v in now.items() if k not in ignored}, sort_keys=True) \
            == json.dumps({k: v for k, v in then.items() if k not in ignored}, sort_keys=True), key
        expected = before.cells()
        if key in REBUDGETED_SINCE:
            method, param, value = REBUDGETED_SINCE[key]
            methods = {m: dict(params) for m, params in now["methods"].items()}
            assert methods[method].pop(param) == value, key
            assert methods == then["methods"], key
            expected = [replace(c, method_params=c.method_params | {param: value})
                        if c.method == method else c for c in expected]
        if key in THINNED_SINCE:
            axes = THINNED_SINCE[key]
            assert {a: v for a, v in after.grid.items() if a not in axes} \
                == {a: v for a, v in before.grid.items() if a not in axes}, key
            assert all(set(after.grid[a]) < set(before.grid[a]) for a in axes), key
            assert all(cell in expected for cell in after.cells()), key
        else:
            assert after.grid == before.grid and after.cells() == expected, key
        if key in REBUDGETED_SINCE:
            others = {k for k, s in build(before).stages.items() if s.method != method}
            assert others < set(build(after).stages), key
        elif key in THINNED_SINCE:
            assert set(build(after).stages) < set(build(before).stages), key
        else:
            assert list(build(after).stages) == list(build(before).stages), key
        checked += 1
    assert checked >= len(former) - 3
