"""Turn a pytest-benchmark JSON file into a markdown table and the inverse scaling figure.

    python tests/bench/render.py .benchmarks/latest.json reports/benchmarks
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402


def markdown_table(df: pd.DataFrame) -> list[str]:
    """Rows of a markdown table (numbers with 4 significant digits)."""

    def cell(v) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return lines


def main(json_path: str, out_dir: str) -> None:
    data = json.loads(Path(json_path).read_text())
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for b in data["benchmarks"]:
        rows.append({"test": b["name"], "median_s": b["stats"]["median"],
                     "min_s": b["stats"]["min"], "rounds": b["stats"]["rounds"],
                     **b.get("extra_info", {})})
    df = pd.DataFrame(rows)
    machine = data.get("machine_info", {})
    lines = ["# Benchmarks", "",
             f"- machine: {machine.get('node', '?')}, "
             f"{machine.get('cpu', {}).get('brand_raw', '?')}",
             f"- commit: {data.get('commit_info', {}).get('id', '?')[:10]}",
             f"- date: {data.get('datetime', '?')}", "",
             *markdown_table(df), ""]
    inverse = df[df["test"].str.startswith("test_inverse_scaling")] if "test" in df else df
    if not inverse.empty and {"m", "K", "T", "solver"} <= set(inverse.columns):
        statuses = sorted(inverse["status"].unique())
        solvers = sorted(inverse["solver"].unique())
        markers = dict(zip(statuses, "oXsD^v", strict=False))
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
        for ax, (axis, fixed) in zip(axes, [("m", {"K": 2, "T": 8}), ("K", {"m": 10, "T": 8}),
                                            ("T", {"m": 10, "K": 2})], strict=True):
            sub = inverse
            for k, v in fixed.items():
                sub = sub[sub[k] == v]
            sns.lineplot(data=sub, x=axis, y="median_s", hue="solver", hue_order=solvers, ax=ax,
                         legend=ax is axes[0])
            sns.scatterplot(data=sub, x=axis, y="median_s", hue="solver", style="status",
                            style_order=statuses, markers=markers,
                            hue_order=solvers, s=60, ax=ax, legend=ax is axes[-1])
            ax.set_yscale("log")
            where = ", ".join(f"{k}={v}" for k, v in fixed.items())
            ax.set_title(f"solve time vs {axis} ({where})")
        fig.suptitle("Inverse solve time (one planted instance per point; the exact and "
                     "big-M solvers stop at 30 s)", fontsize=10)
        fig.tight_layout()
        fig.savefig(out / "inverse_scaling.png", dpi=120)
        lines += ["![inverse solve time](inverse_scaling.png)", ""]
    (out / "README.md").write_text("\n".join(lines))
    print(out / "README.md")


if __name__ == "__main__":
    main(*sys.argv[1:3])
