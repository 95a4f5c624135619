"""Run one experiment from shells with each kernel variable set, and compare the runs tables.

    python reports/reference/kernels/same_numbers.py smoke/av-main OUT_DIR [--workers 2]

Each variant runs ``bench run EXPERIMENT`` in a fresh process whose environment adds that
variant's variables (standing in for another CPU's kernels); ``BENCH_KERNELS=native`` rows
show what the same variables do without the pin. Writes ``OUT_DIR/<variant>.csv`` (the runs
table without its timing columns) and ``OUT_DIR/summary.md``: per variant, whether every
metric equals the first variant's bit for bit, and the largest relative difference.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

VARIANTS = {
    "nothing-set": {},
    "aten-default": {"ATEN_CPU_CAPABILITY": "default"},
    "mkl-compatible": {"MKL_CBWR": "COMPATIBLE"},
    "mkl-auto": {"MKL_CBWR": "AUTO"},
    "threads-4": {"OMP_NUM_THREADS": "4", "MKL_NUM_THREADS": "4", "OPENBLAS_NUM_THREADS": "4"},
    "native-nothing-set": {"BENCH_KERNELS": "native"},
    "native-aten-default": {"BENCH_KERNELS": "native", "ATEN_CPU_CAPABILITY": "default"},
    "native-mkl-compatible": {"BENCH_KERNELS": "native", "MKL_CBWR": "COMPATIBLE"},
    # numpy's and scipy's OpenBLAS, pinned to its Haswell core: another CPU's core type
    "openblas-sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "openblas-skylakex": {"OPENBLAS_CORETYPE": "SkylakeX"},
    "native-openblas-sandybridge": {"BENCH_KERNELS": "native",
                                    "OPENBLAS_CORETYPE": "Sandybridge"},
}
TIMING = ("step_time_median_s", "step_time_p95_s", "wall_time_s", "fit.solve_time_s",
          "fit.wall_s")


def runs_table(results: Path) -> pd.DataFrame:
    """The runs table of the one experiment under ``results``, without timing columns."""
    table = pd.read_parquet(next(results.glob("*/runs.parquet")))
    keep = [c for c in table.columns if c not in TIMING and not c.endswith("_time_s")]
    return table[keep].sort_values("run_id").reset_index(drop=True)


def main() -> int:
    """Run every variant, write the tables and the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment")
    parser.add_argument("out", type=Path)
    parser.add_argument("--workers", default="2")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--keep", action="store_true",
                        help="read a variant's runs table from OUT_DIR/results where a "
                             "finished run left it, instead of running it again")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    tables = {}
    for name in args.variants.split(","):
        results = args.out / "results" / name
        env = {**os.environ, **VARIANTS[name]}
        cmd = [sys.executable, "-m", "bench.cli", "run", args.experiment, "--quiet",
               "--workers", args.workers, "--results", str(results)]
        if not (args.keep and list(results.glob("*/runs.parquet"))):
            subprocess.run(cmd, env=env, check=True)
        tables[name] = runs_table(results)
        tables[name].to_csv(args.out / f"{name}.csv", index=False)
    first_name, first = next(iter(tables.items()))
    lines = [f"# `{args.experiment}` from shells with the kernel variables set", "",
             f"Compared with `{first_name}`: every numeric column of the runs table "
             "(timing columns left out).", "",
             "| variant | variables | bit-identical | columns that differ | largest relative "
             "difference of a reward | reward by run |", "|---|---|---|---|---|---|"]
    for name, table in tables.items():
        numeric = [c for c in first.columns if pd.api.types.is_numeric_dtype(first[c])]
        a, b = first[numeric].to_numpy(float), table[numeric].to_numpy(float)
        same = bool(np.array_equal(a, b, equal_nan=True))
        differ = [c for c in numeric if not np.array_equal(first[c].to_numpy(float),
                                                           table[c].to_numpy(float),
                                                           equal_nan=True)]
        r0, r1 = first["reward"].to_numpy(float), table["reward"].to_numpy(float)
        rel = float(np.max(np.abs(r1 - r0) / np.abs(r0)))
        rewards = ", ".join(f"{m} {r:.6f}" for m, r in zip(table["method"], table["reward"],
                                                           strict=True))
        variables = " ".join(f"`{k}={v}`" for k, v in VARIANTS[name].items()) or "none"
        lines.append(f"| {name} | {variables} | {'yes' if same else 'no'} | "
                     f"{len(differ)} of {len(numeric)} | {rel:.2e} | {rewards} |")
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
