"""Report from a fixture results.jsonl with known values: Table I columns and numbers,
insertion k/n, headline reductions, targets, protocol statement, figures."""

from __future__ import annotations

import csv
import json
import math

import pytest
import yaml

from bctoolkit.experiments.report import TABLE1_COLUMNS, write_report
from bctoolkit.experiments.store import ResultsStore

# method -> ADD-S per episode (mm); pos = ADD-S / 2; ori (deg) = 10 × ADD-S; sym = 5 × ADD-S
ADD_S = {
    "BC-IG": [3.0, 4.0, 5.0],
    "BC-MAP": [4.0, 4.0, 4.0],
    "BCv-SMC": [6.0, 6.0, 6.0],
    "Man-UKF": [5.0, 5.0, 5.0],
    "GTSAM": [8.0, 8.0, 8.0],
    "ICP": [40.0, 40.0, 40.0],
}
INSERTED = {"BC-IG": [True, True, False], "BCv-SMC": [False, False, True]}
GEOMS = ("rect", "arch")


def _steps(final_mm, probes):
    vis = final_mm * 1.5 if probes else final_mm
    out = [{"index": 0, "phase": "prior", "add_s_m": 0.02, "add_m": 0.03, "pos_err_m": 0.01,
            "rot_err_rad": 1.5, "rot_err_sym_rad": 1.0},
           {"index": 1, "phase": "vision", "frame": 1, "add_s_m": vis * 1e-3, "add_m": vis * 1e-3,
            "pos_err_m": vis * 5e-4, "rot_err_rad": math.radians(10 * vis),
            "rot_err_sym_rad": math.radians(5 * vis)}]
    for j in range(probes):
        v = final_mm if j == probes - 1 else vis
        out.append({"index": 2 + j, "phase": "contact", "probe": j + 1, "add_s_m": v * 1e-3,
                    "add_m": v * 1e-3, "pos_err_m": v * 5e-4, "rot_err_rad": math.radians(10 * v),
                    "rot_err_sym_rad": math.radians(5 * v)})
    return out


def write_fixture(d):
    recs = []
    for g in GEOMS:
        for m, vals in ADD_S.items():
            for i, a in enumerate(vals):
                probes = 0 if m in ("BCv-SMC", "ICP") else 2
                ins = INSERTED.get(m, [True, True, True])[i]
                recs.append({"key": f"{g}-{m}-{i}", "status": "ok", "method": m, "geometry": g,
                             "pose_index": i, "seed": 0, "episode_dir": None,
                             "summary": {"add_s_m": a * 1e-3, "add_m": a * 1e-3,
                                         "pos_err_m": a * 5e-4,
                                         "rot_err_rad": math.radians(10 * a),
                                         "rot_err_sym_rad": math.radians(5 * a),
                                         "inserted": ins, "num_probes": probes,
                                         "probes_to_add_s_2mm": None, "wall_s": 1.0, "timings": {}},
                             "steps": _steps(a, probes)})
    # a method that never ran (refuses) and a superseded failure of a key that later succeeded
    recs.append({"key": "rect-FP-0", "status": "error", "method": "FP", "geometry": "rect",
                 "pose_index": 0, "seed": 0,
                 "error": "NotAvailableError: FoundationPose needs CUDA"})
    recs.insert(0, {"key": "rect-BC-IG-0", "status": "error", "method": "BC-IG", "geometry": "rect",
                    "pose_index": 0, "seed": 0, "error": "RuntimeError: transient"})
    with ResultsStore(d) as st:
        for r in recs:
            st.append(r)
    sweep = {"name": "fixture", "seeds": [0], "poses": {"count": 3, "seed": 2026},
             "protocol": {"tuning": {"pose_seed": 7, "count": 2, "seeds": [100]}},
             "resolved": {"methods": list(ADD_S) + ["FP"],
                          "table_poses": [[0.55, 0, 0], [0.551, 0, 1], [0.552, 0, 2]],
                          "tuning_poses": [[0.549, 0.001, 0.3], [0.548, 0.0, 0.1]]}}
    (d / "sweep.yaml").write_text(yaml.safe_dump(sweep))


def test_report_from_fixture(tmp_path):
    write_fixture(tmp_path)
    path = write_report(tmp_path)
    assert path == tmp_path / "report.md"
    with open(tmp_path / "table1.csv") as f:
        r = csv.reader(f)
        header = next(r)
        rows = [dict(zip(header, x, strict=True)) for x in r]
    assert tuple(header) == TABLE1_COLUMNS
    assert len(rows) == len(GEOMS) * len(ADD_S)  # FP never ran: no numeric row
    ig = next(x for x in rows if x["geometry"] == "rect" and x["method"] == "BC-IG")
    assert int(ig["n"]) == 3
    assert float(ig["add_s_mm_mean"]) == pytest.approx(4.0)
    assert float(ig["add_s_mm_std"]) == pytest.approx(1.0)  # sample std of 3, 4, 5
    assert float(ig["pos_mm_mean"]) == pytest.approx(2.0)
    assert float(ig["ori_deg_mean"]) == pytest.approx(40.0)
    assert float(ig["ori_sym_deg_mean"]) == pytest.approx(20.0)
    assert (int(ig["insert_success"]), int(ig["insert_n"])) == (2, 3)

    with open(tmp_path / "episodes.csv") as f:
        eps = list(csv.DictReader(f))
    assert len(eps) == sum(1 for x in rows for _ in range(int(x["n"])))  # one row per episode
    mine = sorted(float(e["add_s_mm"]) for e in eps
                  if e["geometry"] == "rect" and e["method"] == "BC-IG")
    assert mine == pytest.approx([3.0, 4.0, 5.0])  # the cell's episodes, in mm

    head = json.loads((tmp_path / "headline.json").read_text())
    vs = head["over"]["BCv-SMC"]
    assert vs["add_s"] == pytest.approx(1 - 4 / 6)
    assert vs["pos"] == pytest.approx(1 - 2 / 3)
    assert vs["ori"] == pytest.approx(1 - 40 / 60)
    assert head["over"]["Man-UKF"]["add_s"] == pytest.approx(1 - 4 / 5)
    assert head["over"]["Man-UKF"]["per_geometry"]["arch"]["add_s"] == pytest.approx(0.2)
    t = head["targets"]
    assert t["add_s_reduction_vs_vision"]["met"] is True
    # BC-IG - Man-UKF per geometry: -2, -1, 0 mm: the interval reaches 0 (no significant
    # difference on either geometry), over both (6 pairs) it lies below 0
    better = t["significantly_better_on_add_s_every_geometry"]
    assert better["Man-UKF"] == {"met": False, "per_geometry": {"rect": "none", "arch": "none"},
                                 "all": "ours"}
    assert better["ICP"]["met"] is True  # -37, -36, -35 mm on each geometry
    ins = t.pop("insertion_rate")
    assert {k: ins[k] for k in ("target", "k", "n", "met")} == {"target": 0.9, "k": 4, "n": 6,
                                                               "met": False}
    assert ins["ci"] == pytest.approx([0.3000, 0.9032], abs=1e-4)  # Wilson, 4/6 (by hand)

    md = path.read_text()
    assert "not run: NotAvailableError: FoundationPose needs CUDA" in md
    assert "Hold-out: not checked" in md and "tuned only on" not in md
    assert "ADD-S, BC-IG vs Man-UKF: no significant difference on rect, arch (over all " \
           "geometries: BC-IG better)." in md
    assert "ADD-S, BC-IG vs ICP: BC-IG beats ICP on rect, arch" in md
    assert "beats Man-UKF" not in md  # the mean is lower on both, the interval reaches 0
    assert "pose seed 2026" in md and "pose seed 7" in md
    assert "33.3%" in md  # headline ADD-S over BCv-SMC
    assert "**not met**" in md  # insertion
    for fig in ("fig5_ig_vs_map.png", "fig6_probes_insertion.png", "convergence_mean.png",
                "fig4_convergence.png"):
        assert (tmp_path / fig).is_file(), fig
        assert f"]({fig})" in md


def test_report_without_results_is_a_clear_error(tmp_path):
    from bctoolkit.core.errors import ConfigError

    with pytest.raises(ConfigError, match="results.jsonl does not exist"):
        write_report(tmp_path)


def test_cli_report(tmp_path):
    from typer.testing import CliRunner

    from bctoolkit.cli import app

    write_fixture(tmp_path)
    r = CliRunner().invoke(app, ["report", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert "report.md" in r.output and (tmp_path / "headline.json").is_file()


def _jobs(methods=tuple(ADD_S)):
    return [{"key": f"{g}-{m}-{i}", "method": m, "geometry": g, "geometry_index": gi,
             "pose_index": i, "seed": 0}
            for gi, g in enumerate(GEOMS) for m in methods for i in range(3)]


def test_report_counts_only_the_current_sweeps_keys(tmp_path):
    write_fixture(tmp_path)
    jobs = [j for j in _jobs() if not (j["method"] == "BC-IG" and j["pose_index"] == 2)]
    (tmp_path / "jobs.json").write_text(json.dumps(jobs))
    write_report(tmp_path, figures=False)
    with open(tmp_path / "table1.csv") as f:
        rows = list(csv.DictReader(f))
    ig = next(x for x in rows if x["geometry"] == "rect" and x["method"] == "BC-IG")
    assert int(ig["n"]) == 2 and float(ig["add_s_mm_mean"]) == pytest.approx(3.5)
    assert "records of other sweep configurations" in (tmp_path / "report.md").read_text()


def test_report_compares_methods_on_complete_scenarios_only(tmp_path):
    write_fixture(tmp_path)
    jobs = _jobs()
    jobs.append({"key": "arch-NEW-1", "method": "NEW", "geometry": "arch", "geometry_index": 1,
                 "pose_index": 1, "seed": 0})  # not finished yet: scenario (arch, 1, 0) incomplete
    (tmp_path / "jobs.json").write_text(json.dumps(jobs))
    write_report(tmp_path, figures=False)
    with open(tmp_path / "table1.csv") as f:
        rows = list(csv.DictReader(f))
    n = {(x["geometry"], x["method"]): int(x["n"]) for x in rows}
    assert all(v == 2 for (g, _), v in n.items() if g == "arch") and n[("rect", "BC-IG")] == 3
    arch_ig = next(x for x in rows if x["geometry"] == "arch" and x["method"] == "BC-IG")
    assert float(arch_ig["add_s_mm_mean"]) == pytest.approx(4.0)  # episodes 0 and 2: 3 and 5 mm
    md = (tmp_path / "report.md").read_text()
    assert "1 scenarios (geometry, pose, seed) that not every method has finished" in md
    write_report(tmp_path, figures=False, complete_only=False)
    with open(tmp_path / "table1.csv") as f:
        assert all(int(x["n"]) == 3 for x in csv.DictReader(f))


def test_probes_to_threshold_from_steps():
    from bctoolkit.experiments.summary import probes_to

    steps = _steps(3.0, 2)  # prior 20 mm, vision 4.5 mm, probes 4.5 then 3 mm
    assert probes_to(steps, 5.0, scale=1e3) == 0
    assert probes_to(steps, 3.0, scale=1e3) == 2
    assert probes_to(steps, 2.0, scale=1e3) is None
    assert probes_to(_steps(3.0, 0), 3.0, scale=1e3) == 0
    # in the recorded unit (m), and on another key
    assert probes_to(steps, 0.0031) == 2
    assert probes_to(steps, 0.0046, key="add_m") == 0


def test_no_tuning_declaration_when_the_sweep_declares_none(tmp_path):
    """A sweep without ``protocol.tuning`` dumps it as null, and the report prints no
    "Tuning set declared" line (it used to print the defaults); a declared one is printed."""
    from bctoolkit.experiments.ablation import SweepConfig

    write_fixture(tmp_path)
    sweep = yaml.safe_load((tmp_path / "sweep.yaml").read_text())
    bare = SweepConfig.model_validate({"name": "bare", "base": "episode.yaml", "seeds": [0],
                                       "variants": {"BC-IG": {}}})
    assert bare.model_dump(mode="json")["protocol"]["tuning"] is None
    sweep["protocol"] = bare.model_dump(mode="json")["protocol"]
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump(sweep))
    text = write_report(tmp_path).read_text()
    assert "Tuning set declared" not in text
    sweep["protocol"]["tuning"] = {"pose_seed": 7, "count": 2, "seeds": [100]}
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump(sweep))
    text = write_report(tmp_path).read_text()
    assert "2 poses from pose seed 7, inference seeds [100]" in text


def test_the_archive_alone_gives_the_same_report(tmp_path):
    import lzma

    from typer.testing import CliRunner

    from bctoolkit.cli import app

    full, packed = tmp_path / "full", tmp_path / "packed"
    full.mkdir()
    write_fixture(full)
    with ResultsStore(full) as st:  # an error record with its traceback
        st.append({"key": "rect-FP-0", "status": "error", "method": "FP", "geometry": "rect",
                   "pose_index": 0, "seed": 0, "error": "NotAvailableError: again",
                   "traceback": "Traceback ...\n" * 500})
    r = CliRunner().invoke(app, ["report", str(full), "--archive"])
    assert r.exit_code == 0, r.output
    lines = lzma.open(full / "results.jsonl.xz", "rt").read().splitlines()
    recs = [json.loads(x) for x in lines]
    assert len(recs) == len({x["key"] for x in recs}) == len(GEOMS) * len(ADD_S) * 3 + 1
    fp = next(x for x in recs if x["key"] == "rect-FP-0")
    assert fp["error"] == "NotAvailableError: again" and "traceback" not in fp
    packed.mkdir()
    for f in ("results.jsonl.xz", "sweep.yaml"):
        (packed / f).write_bytes((full / f).read_bytes())
    write_report(packed, figures=False)
    for f in ("table1.csv", "episodes.csv"):
        assert (packed / f).read_text() == (full / f).read_text()
    assert json.loads((packed / "headline.json").read_text()) == json.loads(
        (full / "headline.json").read_text())


def test_a_damaged_archive_is_a_typed_error_naming_the_fix(tmp_path):
    from bctoolkit.core.errors import BctoolkitError
    from bctoolkit.experiments.report import archive

    write_fixture(tmp_path)
    p = archive(tmp_path)
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])  # cut short
    (tmp_path / "results.jsonl").unlink()
    with pytest.raises(BctoolkitError, match=r"not a readable \.xz archive.*--archive"):
        write_report(tmp_path, figures=False)
