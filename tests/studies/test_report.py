"""harness/studies/report.py: named cases run on a local Dask cluster, printed as one Markdown table
and saved as JSON (the ablations and the unseen plants)."""
import csv
import json
import math

from harness.studies.cluster import Cluster
from harness.studies.report import run_table


def fake_case(name):
    """What a study's run_case returns, for a name (a module-level function: the workers
    import it)."""
    k = len(name)
    return name, {"rmse": {"x1e": k / 10, "x2e": k / 100, "x3e": 1 / k},
                  "late_max_abs_e": k / 1000, "ended": "completed" if k < 6 else "diverged"}


def test_run_table_prints_the_rows_in_order_and_writes_json(tmp_path, capsys):
    rows = run_table(fake_case, ["abc", "abcdef", "a"], "variant", tmp_path / "o", "t",
                     Cluster(workers=1, progress=False))
    assert list(rows) == ["abc", "abcdef", "a"]
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| variant | x1e | x2e | x3e | max abs e after 10 s | ended |"
    assert lines[1] == "| --- | --- | --- | --- | --- | --- |"
    assert lines[2] == "| abc | 0.3 | 0.03 | 0.3333 | 0.003 | completed |"
    assert lines[3].endswith("| diverged |") and len(lines) == 5
    saved = json.loads((tmp_path / "o" / "t.json").read_text())
    assert saved == rows
    with open(tmp_path / "o" / "t_cases.csv", newline="") as f:      # each case, as it ended
        assert sorted(row["key"] for row in csv.DictReader(f)) == ["a", "abc", "abcdef"] and math.isclose(saved["a"]["rmse"]["x3e"], 1.0)
