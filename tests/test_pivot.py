"""The pivot layout: a metric against a parameter several methods set, the paper's beside."""

import numpy as np
import pandas as pd
import pytest

from bench.reporting import pivot, printed

AXES = ["imitation.model", "imitation.n_demos", "bilevel-learned.n_demos"]


def _runs() -> pd.DataFrame:
    rows = []
    for seed in (0, 1, 2):
        rows.append({"method": "mpc-oracle", "seed": seed, "reward": 100.0 + seed})
        for n in (10, 100):
            rows.append({"method": "bilevel-learned", "seed": seed,
                         "bilevel-learned.n_demos": n, "reward": 90.0 + n / 10 + seed})
            for model, shift in (("knn", 0.0), ("mlp", 5.0)):
                rows.append({"method": "imitation", "seed": seed, "imitation.model": model,
                             "imitation.n_demos": n, "reward": 80.0 + shift + seed})
    return pd.DataFrame(rows)


def _table(lines: list[str]) -> dict[str, list[str]]:
    out = {}
    for line in lines:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("| ") and cells[0] not in ("n_demos", "scenario"):
            out[cells[0]] = cells[1:]
    return out


def test_rows_are_the_parameter_of_whichever_method_sets_it():
    df = _runs()
    values = pivot.row_values(df, AXES, "n_demos")
    assert values[df["method"] == "mpc-oracle"].isna().all()
    assert set(values.dropna()) == {10, 100} and all(type(v) is int for v in values.dropna())
    np.testing.assert_array_equal(values[df["method"] == "bilevel-learned"],
                                  df.loc[df["method"] == "bilevel-learned",
                                         "bilevel-learned.n_demos"])


def test_pivot_table_has_a_row_per_value_and_a_column_per_method_and_other_axis():
    lines = pivot.pivot_lines(_runs(), {"rows": "n_demos"}, AXES, None, "mpc-oracle")
    header = next(ln for ln in lines if ln.startswith("| n_demos |"))
    assert header == ("| n_demos | mpc-oracle | bilevel-learned | imitation (model=knn) | "
                      "imitation (model=mlp) |")
    table = _table(lines)
    assert set(table) == {"10", "100"}
    # the oracle (mean 101) stands in every row; bilevel-learned at 100: mean 101 -> 1.000
    assert table["10"][0] == table["100"][0] == "101.0 ± 1.000 (n 3), 1.000"
    assert table["10"][1] == "92.00 ± 1.000 (n 3), 0.911"
    assert table["100"][1] == "101.0 ± 1.000 (n 3), 1.000"
    assert table["100"][3] == "86.00 ± 1.000 (n 3), 0.851"


def test_the_papers_table_is_laid_out_the_same_way_with_its_own_shares():
    table = printed.load_reference()["av_data_efficiency"]
    lines = pivot.pivot_lines(_runs(), {"rows": "n_demos"}, AXES, table, "mpc-oracle")
    paper = lines[lines.index("The paper's table (`av_data_efficiency`), in the same layout:"):]
    assert paper[2] == "| n_demos | mpc-oracle | bilevel-learned | imitation |"
    rows = _table(paper)
    assert rows["100"][1] == "35,019 ± 53.00, 0.980"  # 35019 / 35725
    assert rows["2000"] == ["–", "–", "33,285 ± 203.6, 0.932"]


def test_pivot_figure_draws_a_log_axis(tmp_path):
    path = pivot.pivot_figure(_runs(), {"rows": "n_demos"}, AXES, "av", tmp_path)
    assert path is not None and path.stat().st_size > 1000
    # one value of the parameter is no curve
    one = _runs().query("`imitation.n_demos` != 100 and `bilevel-learned.n_demos` != 100")
    assert pivot.pivot_figure(one, {"rows": "n_demos"}, AXES, "av", tmp_path) is None


def test_rows_of_a_task_parameter_share_the_oracle_of_their_own_row():
    df = pd.DataFrame([{"method": m, "seed": s, "av.scenario": city, "reward": base * k}
                       for city, base in (("a", 100.0), ("b", 10.0)) for s in (0, 1)
                       for m, k in (("mpc-oracle", 1.0), ("learned", 0.5))])
    lines = pivot.pivot_lines(df, {"rows": "scenario"}, ["av.scenario"], None, "mpc-oracle")
    table = _table(lines)
    assert table["a"][1].endswith(", 0.500") and table["b"][1].endswith(", 0.500")
    assert table["b"][0].endswith(", 1.000")
    # names are rows of the table, never a log axis
    assert pivot.pivot_figure(df, {"rows": "scenario"}, ["av.scenario"], "av", None) is None


def _cities() -> pd.DataFrame:
    """Two cities, three seeds: learned closes half the gap in a, none of it in b."""
    rows = []
    for city, oracle in (("a", 100.0), ("b", 50.0)):
        for s in (0, 1, 2):
            for method, value in (("mpc-oracle", oracle), ("original", oracle - 20),
                                  ("learned", oracle - 10 + s if city == "a" else oracle - 21)):
                rows.append({"method": method, "seed": s, "av.scenario": city,
                             "reward": value, "run_id": f"{method}-{city}-{s}"})
    return pd.DataFrame(rows)


GAP = {"oracle": "mpc-oracle", "original": "original", "learned": "learned"}


def test_a_summary_row_has_its_gap_closed_and_the_seeds_learned_wins():
    cfg = {"rows": "scenario", "gap_closed": True}
    lines = pivot.pivot_lines(_cities(), cfg, ["av.scenario"], None, "mpc-oracle", GAP)
    header = next(ln for ln in lines if ln.startswith("| scenario |"))
    assert header.endswith("| gap closed [95% CI] | learned > original (k/n seeds) |")
    table = _table(lines)
    # a: learned at oracle - 10 + s: mean 91 of a gap 80 -> 100: (91 - 80) / 20 = 0.55
    assert table["a"][3].startswith("0.550 [") and table["a"][3].endswith("(n 3)")
    assert table["a"][4] == "3/3"
    # b: learned 1 below the original on every seed: -1 / 20
    assert table["b"][3].startswith("-0.0500") and table["b"][4] == "0/3"
    # without the switch the table has the methods only
    plain = _table(pivot.pivot_lines(_cities(), {"rows": "scenario"}, ["av.scenario"], None,
                                     "mpc-oracle", GAP))
    assert len(plain["a"]) == 3


class _Scenario:
    def __init__(self, n: int) -> None:
        self.n, self.fleet = n, 10 * n


class _Task:
    def __init__(self, n: int) -> None:
        self.scenario = _Scenario(n)

    def label(self) -> str:
        return f"{self.scenario.n} nodes"


def test_described_columns_are_read_from_the_task_of_each_row():
    df = _cities()
    built = []

    def task_of(run_id: str) -> _Task:
        built.append(run_id)
        return _Task(3 if run_id.endswith(("-a-0", "-a-1", "-a-2")) else 7)

    cfg = {"rows": "scenario", "describe": {"regions": "scenario.n", "fleet": "scenario.fleet",
                                            "label": "label"}}
    described = pivot.describe_rows(df, cfg, ["av.scenario"], task_of)
    assert described == {"a": {"regions": "3", "fleet": "30", "label": "3 nodes"},
                         "b": {"regions": "7", "fleet": "70", "label": "7 nodes"}}
    assert len(built) == 2  # one task a row
    lines = pivot.pivot_lines(df, cfg, ["av.scenario"], None, "mpc-oracle", None, described)
    header = next(ln for ln in lines if ln.startswith("| scenario |"))
    assert header.startswith("| scenario | regions | fleet | label | mpc-oracle |")
    assert _table(lines)["b"][:3] == ["7", "70", "7 nodes"]


def test_a_missing_task_attribute_names_the_column_and_the_path():
    cfg = {"rows": "scenario", "describe": {"regions": "scenario.regions"}}
    with pytest.raises(ValueError, match=r"report\.pivot\.describe\.regions: _Scenario has no "
                                         r"attribute 'regions'"):
        pivot.describe_rows(_cities(), cfg, ["av.scenario"], lambda run_id: _Task(3))
