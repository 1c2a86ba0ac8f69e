"""The paper's claims checked on a sweep (experiments/claims.py): known verdicts on a synthetic
sweep where each claim is built to hold, fail or be contradicted."""

from __future__ import annotations

import json
import math

import numpy as np
import yaml

from bctoolkit.experiments.report import write_report
from bctoolkit.experiments.store import ResultsStore

GEOMS = ("rectangle_teeth", "ellipse_teeth")
N = 6
# method -> (ADD-S mm, orientation deg, probes to ADD ≤ 2 mm, inserted)
METHODS = {"BC-IG": (1.0, 2.0, 1, True), "BC-MAP": (1.2, 3.0, 3, True),
           "BC-TS": (1.3, 3.0, 4, True), "BCv-SMC": (3.0, 40.0, None, False),
           "Man-UKF": (0.5, 1.0, 0, True)}


def _sweep(d, methods=METHODS):
    rng = np.random.default_rng(0)
    with ResultsStore(d) as st:
        for g in GEOMS:
            for i in range(N):
                for m, (a, ori, probes, ins) in methods.items():
                    a_mm = a * (1 + 0.1 * rng.standard_normal())
                    st.append({"key": f"{g}-{m}-{i}", "status": "ok", "method": m,
                               "geometry": g, "pose_index": i, "seed": 0, "episode_dir": None,
                               "summary": {"add_s_m": a_mm * 1e-3, "add_m": a_mm * 1e-3,
                                           "pos_err_m": a_mm * 5e-4,
                                           "rot_err_rad": math.radians(ori + rng.random()),
                                           "rot_err_sym_rad": math.radians(ori + rng.random()),
                                           "inserted": ins, "num_probes": 2,
                                           "probes_to_add_2mm": probes,
                                           "probes_to_add_s_2mm": probes,
                                           "wall_s": 1.0, "timings": {}},
                               "steps": []})
    (d / "sweep.yaml").write_text(yaml.safe_dump({"name": "claims", "seeds": [0],
                                                  "resolved": {"methods": list(methods)}}))
    write_report(d, figures=False)
    return {c["claim"]: c for c in json.loads((d / "headline.json").read_text())["claims"]}


def _one(claims, start):
    return next(c for k, c in claims.items() if k.startswith(start))


def test_claims_get_their_built_in_verdicts(tmp_path):
    claims = _sweep(tmp_path)
    c = _one(claims, "BC-IG reduces ADD-S over BCv-SMC averaged")
    assert c["verdict"] == "supported" and c["paper"] == 0.358
    assert c["value"] > 0.6 and c["magnitude"] == "larger than the paper's"
    assert _one(claims, "BC-IG reduces ADD-S over Man-UKF averaged")["verdict"] == "contradicted"
    every = _one(claims, "BC-IG outperforms Man-UKF")
    assert every["verdict"] == "contradicted"
    assert every["per_geometry"] == {g: "other" for g in GEOMS}
    for name in ("ADD", "ADD-S"):  # the caption's metric and the text's
        fewer = _one(claims, f"BC-IG reaches {name} ≤")
        assert fewer["verdict"] == "supported" and fewer["better_on"] == list(GEOMS)
    more = _one(claims, "BC-IG inserts more often")  # all insert: no difference
    assert more["verdict"] == "not supported" and more["better_on"] == []
    ab = _one(claims, "BC-IG improves insertion success")
    assert ab["verdict"] == "supported" and ab["value"] == 1.0
    assert _one(claims, "BC-IG resolves orientation")["verdict"] == "supported"
    ori = _one(claims, "BC-IG reduces orientation error over BCv-SMC averaged")
    assert ori["verdict"] == "supported" and ori["ori_sym"]["value"] > 0.9
    # per geometry as well
    assert claims["BC-IG reduces ADD-S over BCv-SMC on rectangle_teeth by 37.5%"]["verdict"] \
        == "supported"
    md = (tmp_path / "report.md").read_text()
    assert "## The paper's claims, checked on this sweep" in md and "**contradicted**" in md


def test_claims_without_the_methods_are_not_evaluated(tmp_path):
    claims = _sweep(tmp_path, {m: METHODS[m] for m in ("BC-IG", "Man-UKF")})
    assert _one(claims, "BC-IG reduces ADD-S over BCv-SMC averaged")["verdict"] == "not evaluated"
    fewer = _one(claims, "BC-IG reaches ADD ≤")
    assert fewer["verdict"] == "not evaluated" and "BC-MAP" in fewer["why"]
    assert _one(claims, "BC-IG improves insertion success")["verdict"] == "not evaluated"
    assert _one(claims, "BC-IG outperforms Man-UKF")["verdict"] == "contradicted"
