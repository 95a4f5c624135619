"""The table "Why AV differs from the paper": one row per candidate cause and arm, read from
the ablations' report data (``tables/av-reward.csv``, ``av-gap-closed.csv``,
``av-comparisons.csv`` beside each report). Usage:
``python reports/reference/why_av.py [REPORTS_DIR]`` (default ``reports/reference``); an
ablation whose report is not there yet is listed as not run.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

CAUSES = [
    ("a. what the subgoal counts", "av-subgoal-form", "av.subgoal_form",
     "(eq:reb): q_t - A(f_t + g_t) >= q_hat_t, trips and moves in one program"),
    ("b. the expert's foresight", "av-demo-expert", "av.demo_expert",
     '"expert demonstrations by simulating a full-horizon MPC"; the oracle is "MPC with '
     'long-time horizon"'),
    ("c. where the demos come from", "av-demo-sampling", "bilevel-learned.demo_sampling",
     '"T_e is chosen to cover diverse operating conditions and does not have to consist of '
     'consecutive time steps"'),
    ("d. the stability weight", "av-stability-weight", "bilevel-original.l",
     '"small quadratic terms" in the learned FOP only'),
    ("e. the RL budget", "av-rl-budget", None,
     '"10000 training episodes", Adam "5 x 10^-5"'),
    ("f. the episode length", "av-episode-length", "av.steps",
     '"a maximum of 50 decision steps per episode"'),
]


def _interval(mean: float, low: float, high: float, digits: int = 0) -> str:
    if pd.isna(mean):
        return "–"
    if pd.isna(low) or pd.isna(high):
        return f"{mean:,.{digits}f}"
    return f"{mean:,.{digits}f} [{low:,.{digits}f}, {high:,.{digits}f}]"


def _points(frame: pd.DataFrame) -> pd.DataFrame:
    """The frame with its ``point`` column as text ("" where the table has one point)."""
    return frame.assign(point=[p if isinstance(p, str) else "" for p in frame["point"]])


def _mean(reward: pd.DataFrame, method: str, axis: str | None, value: str) -> str:
    """The method's mean reward with its interval at the arm ``axis`` = ``value`` (a row
    without the axis: the axis is not the method's, its one row serves every arm)."""
    sub = reward[reward["method"] == method]
    if axis is not None and axis in sub and value:
        sub = sub[sub[axis].isna() | (sub[axis].astype(str) == value)]
    if sub.empty:
        return "–"
    r = sub.iloc[0]
    return _interval(r["mean"], r["ci_low"], r["ci_high"])


def rows(reports: Path) -> list[str]:
    """The markdown rows, one per arm of each ablation."""
    out = []
    for cause, experiment, axis, paper in CAUSES:
        folder = reports / f"{experiment}-quick" / "tables"
        if not (folder / "av-gap-closed.csv").is_file():
            out.append(f"| {cause} | {paper} | `{experiment}`: not run yet | | | | |")
            continue
        reward = pd.read_csv(folder / "av-reward.csv")
        gap = _points(pd.read_csv(folder / "av-gap-closed.csv"))
        comparisons = _points(pd.read_csv(folder / "av-comparisons.csv"))
        comparisons = comparisons[(comparisons["A"] == "bilevel-learned")
                                  & (comparisons["B"] == "bilevel-original")
                                  & (comparisons["metric"] == "reward")]
        first = True
        for _, g in gap[gap["metric"] == "reward"].iterrows():
            point = g["point"]
            value = point.split("=", 1)[1] if "=" in point else ""

            k = comparisons[comparisons["point"] == point]
            kn = f"{int(k['k'].iloc[0])}/{int(k['n'].iloc[0])}" if len(k) else "–"
            arm = f"`{experiment}` {point}" if point else f"`{experiment}`"
            head = f"{cause} | {paper}" if first else " | "
            first = False
            out.append(f"| {head} | {arm} | {_mean(reward, 'bilevel-learned', axis, value)} | "
                       f"{_mean(reward, 'bilevel-original', axis, value)} | "
                       f"{_interval(g['gap_closed'], g['ci_low'], g['ci_high'], 3)} | {kn} |")
    return out


def main(argv: list[str]) -> None:
    """Print the table."""
    reports = Path(argv[0]) if argv else Path("reports/reference")
    print("| cause | the paper's text | ablation (arm) | bilevel-learned reward [95% CI] | "
          "bilevel-original reward [95% CI] | gap closed [95% CI] | learned ahead (k/n "
          "seeds) |")
    print("|---|---|---|---|---|---|---|")
    for line in rows(reports):
        print(line)


if __name__ == "__main__":
    main(sys.argv[1:])
