"""The pivot layout: a metric against a parameter several methods set, the paper's beside."""

import numpy as np
import pandas as pd

from bench import pivot, reference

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
    table = reference.load_reference()["av_data_efficiency"]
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
