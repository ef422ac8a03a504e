"""Run named reference-simulation cases on 2 processes and print/save one table (the
ablations and the unseen plants)."""
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def run_table(run_case, names, first_column, out_file):
    """run_case(name) -> (name, metrics.result_summary(result)); prints a Markdown table and
    writes the rows as JSON to out_file."""
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = dict(pool.map(run_case, names))
    print(f"| {first_column} | x1e | x2e | x3e | max abs e after 10 s | ended |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, row in rows.items():
        cells = " | ".join(f"{row['rmse'][k]:.4g}" for k in ("x1e", "x2e", "x3e"))
        print(f"| {name} | {cells} | {row['late_max_abs_e']:.3g} | {row['ended']} |")
    Path(out_file).parent.mkdir(parents=True, exist_ok=True)
    Path(out_file).write_text(json.dumps(rows, indent=2, default=str) + "\n")
    return rows
