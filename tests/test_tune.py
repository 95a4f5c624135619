"""bench tune: an Optuna study finds a known optimum, resumes, and refuses bad input."""

import pandas as pd
import pytest
import yaml

from bench import cli
from bench.core import registry
from bench.engine import tune
from bench.spec import SpecError
from tests.conftest import toy_exp


def write_exp(tmp_path, **params):
    """Noise-free LQR: the Riccati gain is optimal on every episode, not only on average."""
    exp = toy_exp("scaled-riccati", **params)
    exp["tasks"]["lqr"]["noise"] = 0.0
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(exp))
    return path


def tune_args(path, tmp_path, *extra):
    return ["tune", str(path), "--method", "toy-scaled-riccati", "--param", "scale=0.2:2.0",
            "--metric", "regret", "--seeds", "5,6", "--results", str(tmp_path),
            "--executor", "serial", *extra]


def test_study_finds_the_riccati_gain_and_resumes(tmp_path, capsys):
    path = write_exp(tmp_path)
    assert cli.main(tune_args(path, tmp_path, "--trials", "12")) == 0
    out = capsys.readouterr().out
    folder = tmp_path / "toy-scaled-riccati-tune-toy-scaled-riccati-smoke"
    best = yaml.safe_load((folder / "tune" / "toy-scaled-riccati-best.yaml").read_text())
    trials = pd.read_csv(folder / "tune" / "toy-scaled-riccati.csv")
    assert len(trials) == 12 and best["direction"] == "minimize"
    # the optimum of u = -s K x is s = 1 (regret 0); the best trial is the lowest one
    assert best["params"]["scale"] == pytest.approx(1.0, abs=0.25)
    assert best["value"] == pytest.approx(trials["value"].min())
    assert -1e-9 <= best["value"] < trials["value"].max() / 4
    assert "best regret (minimize)" in out and "toy-scaled-riccati: {\"scale\":" in out
    # rerunning with more trials resumes the study: the first 12 are kept as they were
    assert cli.main(tune_args(path, tmp_path, "--trials", "14")) == 0
    again = pd.read_csv(folder / "tune" / "toy-scaled-riccati.csv")
    assert len(again) == 14
    pd.testing.assert_series_equal(again["value"][:12], trials["value"])


def test_failed_trials_are_counted_and_the_study_goes_on(tmp_path, capsys):
    path = write_exp(tmp_path, fail_above=1.0)
    assert cli.main(tune_args(path, tmp_path, "--trials", "6")) == 0
    out = capsys.readouterr().out
    folder = tmp_path / "toy-scaled-riccati-tune-toy-scaled-riccati-smoke"
    trials = pd.read_csv(folder / "tune" / "toy-scaled-riccati.csv")
    failed = trials["state"] == "FAIL"
    assert failed.any() and (trials.loc[failed, "params_scale"] > 1.0).all()
    assert (trials.loc[~failed, "params_scale"] <= 1.0).all()
    assert f"{int(failed.sum())} failed" in out


def test_a_study_whose_every_trial_fails_says_so(tmp_path, capsys):
    path = write_exp(tmp_path, fail_above=0.0)
    assert cli.main(tune_args(path, tmp_path, "--trials", "2")) == cli.EXIT_FAILED
    assert "every trial of the study" in capsys.readouterr().err


@pytest.mark.parametrize("item, reason", [
    ("scal=0:1", "not a parameter of method 'toy-scaled-riccati' (did you mean 'scale'?)"),
    ("scale", "expected NAME=LOW:HIGH"),
    ("scale=2:1", "need LOW < HIGH"),
    ("scale=0:1:log", "LOW > 0 on a log scale"),
    ("scale=a:b", "must be numbers"),
    ("scale=0.5", "at least two choices"),
])
def test_bad_search_spaces_name_the_parameter_and_the_reason(item, reason):
    registry.import_plugins(["tests.plugins.toy"])
    with pytest.raises(SpecError, match="--param") as err:
        tune.parse_space(item, "toy-scaled-riccati")
    assert reason in str(err.value)


def test_cli_refuses_unknown_metric_method_and_nothing_runs(tmp_path, capsys):
    path = write_exp(tmp_path)
    args = tune_args(path, tmp_path)
    args[args.index("regret")] = "speed"
    assert cli.main(args) == cli.EXIT_BAD_INPUT
    assert "--metric: 'speed' is not a metric of task 'lqr'" in capsys.readouterr().err
    args = tune_args(path, tmp_path)
    args[args.index("toy-scaled-riccati")] = "linear-bc"
    assert cli.main(args) == cli.EXIT_BAD_INPUT
    assert "--method: 'linear-bc' is not in the experiment's methods" in capsys.readouterr().err
    args = tune_args(path, tmp_path)
    args[args.index("5,6")] = "5,six"
    assert cli.main(args) == cli.EXIT_BAD_INPUT
    assert "--seeds: expected comma-separated integers, got '5,six'" in capsys.readouterr().err
    assert not any(tmp_path.glob("*tune*"))


def test_readme_tune_example_parses():
    from tests.conftest import ROOT

    readme = (ROOT / "README.md").read_text()
    command = readme.split("bench tune ", 1)[1].split("```", 1)[0].replace("\\\n", " ")
    args = command.split()
    exp = cli._load(args[0], None)
    method = args[args.index("--method") + 1]
    items = [args[i + 1] for i, a in enumerate(args) if a == "--param"]
    spaces = [tune.parse_space(item, method) for item in items]
    assert method in exp.methods and {s.name for s in spaces} == {"K", "rho", "demo_sampling"}
    assert [s.kind for s in spaces] == ["int", "float", "choice"] and spaces[1].log
