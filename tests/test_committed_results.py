"""The committed full-protocol table (results/table1/) is what its archived records give: the
report rebuilt from results.jsonl.xz alone reproduces table1.csv and episodes.csv, and the
hold-out check passes against the committed tuning manifest."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from bctoolkit.experiments.report import write_report

REPO = Path(__file__).resolve().parents[1]
TABLE = REPO / "results" / "table1"


def test_committed_table1_is_rebuilt_from_its_archive(tmp_path):
    d = tmp_path / "table1"
    d.mkdir()
    for f in ("results.jsonl.xz", "sweep.yaml", "manifest.json"):
        shutil.copy(TABLE / f, d / f)
    # sweep.yaml names the tuning manifest relative to results/table1
    shutil.copytree(REPO / "results" / "tuning", tmp_path / "tuning")
    write_report(d, figures=False)
    for f in ("table1.csv", "episodes.csv"):
        assert (d / f).read_text() == (TABLE / f).read_text(), f
    head = json.loads((d / "headline.json").read_text())
    assert head["holdout"]["passed"] is True and head["holdout"]["n_tuning"] == 150
    assert head["holdout"]["n_table"] == 500
    rows = [x.split(",") for x in (d / "table1.csv").read_text().splitlines()[1:]]
    n = {(r[0], r[1]): int(r[2]) for r in rows}
    assert len(n) == 5 * 11 and set(n.values()) == {100}  # every runnable method, every cell
