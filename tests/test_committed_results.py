"""The committed full-protocol table (results/table1/) is what its archived records give: the
report rebuilt from results.jsonl.xz alone reproduces table1.csv and episodes.csv, and the
hold-out check passes against the committed tuning manifest."""
from __future__ import annotations

import csv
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


def _readme_table1() -> dict[str, list[str]]:
    """The README's full-protocol table: method -> its cells (5 geometries, then inserted)."""
    text = (REPO / "README.md").read_text()
    block = text[text.index("## Results (the paper's protocol, committed in `results/table1/`)"):]
    block = block[block.index("| method |"):]
    rows = {}
    for line in block.splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    return rows


def test_readme_headline_table_is_results_table1():
    """Every cell of the README's full-protocol table is results/table1/table1.csv's."""
    csv_rows = list(csv.DictReader((TABLE / "table1.csv").open()))
    geoms = list(dict.fromkeys(r["geometry"] for r in csv_rows))
    cell = {(r["geometry"], r["method"]): r for r in csv_rows}
    readme = _readme_table1()
    assert set(readme) == {r["method"] for r in csv_rows}
    for m, cells in readme.items():
        k = n = 0
        for g, got in zip(geoms, cells[:5], strict=True):
            r = cell[(g, m)]
            want = (f'{float(r["add_s_mm_mean"]):.2f} [{float(r["add_s_mm_ci_lo"]):.2f}, '
                    f'{float(r["add_s_mm_ci_hi"]):.2f}]')
            assert got == want, (m, g, got, want)
            k, n = k + int(r["insert_success"]), n + int(r["insert_n"])
        assert cells[5] == f"{k}/{n}", (m, cells[5])
    head = json.loads((TABLE / "headline.json").read_text())
    text = (REPO / "README.md").read_text()
    for other in ("BCv-SMC", "Man-UKF"):
        o = head["over"][other]
        lo, hi = o["ci"]["add_s"]
        assert f"**{100 * o['add_s']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]** over {other}" in text
