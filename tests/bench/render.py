"""Turn a pytest-benchmark JSON file into a markdown table and the inverse scaling figure,
each figure beside the committed baseline's as a ratio (a regression shows at a glance).

    python tests/bench/render.py .benchmarks/latest.json reports/benchmarks [BASELINE]

``BASELINE`` (default ``tests/bench/baseline.json``) is a run kept as data: each benchmark's
median and min, and the machine and commit it ran on (:func:`baseline_of`).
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


BASELINE = Path(__file__).with_name("baseline.json")


def baseline_of(data: dict) -> dict:
    """What a run keeps as a baseline: per benchmark its median and min (seconds), and the
    machine (CPU, cores), commit and date it ran on."""
    machine = data.get("machine_info", {})
    return {"machine": {"cpu": machine.get("cpu", {}).get("brand_raw"),
                        "cores": machine.get("cpu", {}).get("count"),
                        "python": machine.get("python_version")},
            "commit": data.get("commit_info", {}).get("id"),
            "date": data.get("datetime"),
            "benchmarks": {b["name"]: {"median_s": b["stats"]["median"],
                                       "min_s": b["stats"]["min"]}
                           for b in data["benchmarks"]}}


def main(json_path: str, out_dir: str, baseline: str | Path = BASELINE) -> None:
    data = json.loads(Path(json_path).read_text())
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = json.loads(Path(baseline).read_text()) if Path(baseline).is_file() else None
    kept = (base or {}).get("benchmarks", {})
    rows = []
    for b in data["benchmarks"]:
        then = kept.get(b["name"], {}).get("median_s")
        rows.append({"test": b["name"], "median_s": b["stats"]["median"],
                     "min_s": b["stats"]["min"], "rounds": b["stats"]["rounds"],
                     "baseline_median_s": then if then is not None else float("nan"),
                     "ratio": b["stats"]["median"] / then if then else float("nan"),
                     **b.get("extra_info", {})})
    df = pd.DataFrame(rows)
    machine = data.get("machine_info", {})
    lines = ["# Benchmarks", "",
             f"- machine: {machine.get('node', '?')}, "
             f"{machine.get('cpu', {}).get('brand_raw', '?')}",
             f"- commit: {data.get('commit_info', {}).get('id', '?')[:10]}",
             f"- date: {data.get('datetime', '?')}"]
    if base:
        lines.append(f"- baseline: `{Path(baseline).name}`, commit "
                     f"{str(base.get('commit'))[:10]}, {base['machine'].get('cpu')} "
                     f"({base['machine'].get('cores')} cores), {base.get('date')}; ratio = "
                     f"median now / the baseline's (compare on the same kind of machine)")
    lines += ["", *markdown_table(df), ""]
    for r in rows:
        ratio = r["ratio"]
        print(f"{r['test']:<60} {r['median_s']:>10.4g} s"
              + (f"   x{ratio:.2f} of the baseline" if ratio == ratio else "   (no baseline)"))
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
    if len(sys.argv) > 1 and sys.argv[1] == "--baseline":  # keep a run as the baseline
        kept = baseline_of(json.loads(Path(sys.argv[2]).read_text()))
        BASELINE.write_text(json.dumps(kept, indent=1, sort_keys=True) + "\n")
        print(f"{BASELINE}: {len(kept['benchmarks'])} benchmarks")
    else:
        main(*sys.argv[1:4])
