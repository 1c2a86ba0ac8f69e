"""examples/paper_deviations.py: paired differences against the reference on shared
scenarios, with a paired bootstrap interval."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

MOD = runpy.run_path(str(Path(__file__).parents[1] / "examples" / "paper_deviations.py"))


def _rec(method, geometry, pose, add_mm, inserted, seed=100, status="ok"):
    return {"key": f"{method}-{geometry}-{pose}-{seed}", "method": method, "geometry": geometry,
            "pose_index": pose, "seed": seed, "status": status,
            "summary": {"add_s_m": add_mm * 1e-3, "inserted": inserted}}


def test_constant_difference_has_a_zero_width_interval():
    m, lo, hi = MOD["paired_bootstrap"](np.full(7, 1.5), np.random.default_rng(0))
    assert (m, lo, hi) == pytest.approx((1.5, 1.5, 1.5))


def test_interval_brackets_the_mean_and_shrinks_with_n():
    rng = np.random.default_rng(1)
    d = rng.normal(0.3, 1.0, 400)
    m, lo, hi = MOD["paired_bootstrap"](d, np.random.default_rng(2))
    assert lo < m < hi and m == pytest.approx(d.mean())
    m4, lo4, hi4 = MOD["paired_bootstrap"](d[:25], np.random.default_rng(2))
    assert (hi - lo) < (hi4 - lo4)
    # ≈ the normal interval ±1.96 s/√n
    assert hi - lo == pytest.approx(2 * 1.96 * d.std(ddof=1) / np.sqrt(len(d)), rel=0.1)


def test_pairs_only_shared_scenarios_and_skips_failures(tmp_path):
    recs = [_rec("BC-IG", "arch", 0, 1.0, True), _rec("BC-IG", "arch", 1, 2.0, True),
            _rec("BC-IG", "arch", 2, 9.0, False),
            _rec("off:x", "arch", 0, 3.0, False), _rec("off:x", "arch", 1, 2.5, True),
            _rec("off:x", "arch", 2, 0.0, True, status="error"),
            _rec("off:x", "ellipse", 0, 7.0, True)]  # no reference episode: unpaired
    rows = MOD["deviation_effects"](recs, "BC-IG")
    assert rows == MOD["deviation_effects"](recs, "BC-IG", complete=False)  # two methods
    (row,) = rows
    assert row["method"] == "off:x" and row["n"] == 2
    assert row["d_add_s_mm"][0] == pytest.approx(((3.0 - 1.0) + (2.5 - 2.0)) / 2)
    assert row["d_insert"][0] == pytest.approx(-0.5)
    p = tmp_path / "results.jsonl"
    p.write_text("".join(json.dumps(r) + "\n" for r in recs))
    MOD["main"]([str(p)])
    assert json.loads((tmp_path / "paper_deviations.json").read_text())["rows"][0]["n"] == 2


def test_complete_restricts_every_method_to_the_same_scenarios():
    recs = [_rec("BC-IG", "arch", p, 1.0, True) for p in range(3)]
    recs += [_rec("A", "arch", p, 2.0, True) for p in range(3)]
    recs += [_rec("B", "arch", p, 3.0, True) for p in range(2)]  # B has not finished pose 2
    n = {r["method"]: r["n"] for r in MOD["deviation_effects"](recs, "BC-IG")}
    assert n == {"A": 2, "B": 2}
    n = {r["method"]: r["n"] for r in MOD["deviation_effects"](recs, "BC-IG", complete=False)}
    assert n == {"A": 3, "B": 2}


def test_exclude_leaves_a_method_out(tmp_path):
    recs = [_rec("BC-IG", "arch", p, 1.0, True) for p in range(3)]
    recs += [_rec("A", "arch", p, 2.0, True) for p in range(3)]
    recs += [_rec("B", "arch", 0, 3.0, True)]
    p = tmp_path / "results.jsonl"
    p.write_text("".join(json.dumps(r) + "\n" for r in recs))
    rows = MOD["main"]([str(p), "--exclude", "B"])
    assert [(r["method"], r["n"]) for r in rows] == [("A", 3)]
