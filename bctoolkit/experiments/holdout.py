"""The hold-out check: a table sweep's scenarios against the tuning sweeps' scenarios.

Every sweep writes ``manifest.json`` into its directory (:func:`sweep_manifest`): its name,
the code commit, and one entry per scenario (geometry, hole pose ``X_WO`` = (x, y, θ) in m and
rad, inference seed, the geometry's yaw symmetry order and a hash of the three). The report
reads the table's manifest and the tuning manifests it is given and :func:`holdout_check`
fails when a table scenario lies within ``POSE_TOL_MM`` AND ``YAW_TOL_DEG`` of a tuning
scenario, or the two share an inference seed.

Yaw distances are taken modulo the symmetry both geometries share: ``2π / gcd(n_a, n_b)``
for yaw symmetry orders ``n_a``, ``n_b`` (2π when an order is unknown).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import yaml

from bctoolkit.core.config import build
from bctoolkit.core.errors import BctoolkitError, ConfigError
from bctoolkit.experiments.store import (
    config_key,
    read_records,
    results_path,
    to_jsonable,
)

__all__ = ["MANIFEST_FILE", "POSE_TOL_MM", "YAW_TOL_DEG", "HoldoutError", "code_commit",
           "scenario_hash", "symmetry_order", "sweep_manifest", "manifest_from_records",
           "write_manifest", "read_manifest", "pose_distances", "holdout_check"]

MANIFEST_FILE = "manifest.json"
POSE_TOL_MM = 2.0  # a table pose this close to a tuning pose (and YAW_TOL_DEG) overlaps it
YAW_TOL_DEG = 2.0


class HoldoutError(ConfigError):
    """A tuning manifest is missing or unreadable."""


def code_commit() -> str:
    """``git rev-parse HEAD`` of the bctoolkit checkout this process runs; "unknown" outside a
    git checkout."""
    import bctoolkit

    root = Path(bctoolkit.__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def scenario_hash(geometry: dict, X_WO, seed: int) -> str:
    """16-hex-digit hash of a scenario: resolved geometry section, hole pose, seed."""
    return config_key({"geometry": geometry, "X_WO": [float(x) for x in X_WO],
                       "seed": int(seed)})


def symmetry_order(geometry: dict) -> int | None:
    """The yaw symmetry order n (C_n: the number of its ``symmetry`` angles) of a resolved
    geometry section; None if it cannot be built here."""
    try:
        return max(1, len(np.atleast_1d(build("geometry", geometry).symmetry)))
    except (BctoolkitError, ValueError, TypeError, AttributeError, OSError):
        return None


def sweep_manifest(name: str, jobs: list[dict]) -> dict:
    """The manifest of a sweep's jobs (``ablation.expand``): one entry per scenario (geometry,
    pose, seed), shared by the methods that run it."""
    scenarios: dict[str, dict] = {}
    orders: dict[str, int | None] = {}
    for j in jobs:
        geom = j["config"]["scenario"]["geometry"]
        X_WO = j["config"]["scenario"]["hole_pose"]
        h = scenario_hash(geom, X_WO, j["seed"])
        if h in scenarios:
            continue
        gkey = json.dumps(geom, sort_keys=True)
        if gkey not in orders:
            orders[gkey] = symmetry_order(geom)
        scenarios[h] = {"hash": h, "geometry": j["geometry"], "symmetry_order": orders[gkey],
                        "X_WO": [float(x) for x in X_WO], "seed": int(j["seed"]),
                        "pose_index": int(j["pose_index"])}
    return to_jsonable({"sweep": name, "code": code_commit(), "num_jobs": len(jobs),
                        "scenarios": list(scenarios.values())})


def write_manifest(out: str | Path, manifest: dict) -> Path:
    """Write ``manifest.json`` into a sweep directory (atomically)."""
    path = Path(out) / MANIFEST_FILE
    tmp = path.with_name(MANIFEST_FILE + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1))
    tmp.replace(path)
    return path


def manifest_from_records(name: str, records: list[dict], table_poses=(),
                          path: str = "?") -> dict:
    """The manifest of the scenarios a sweep's records ran (a sweep from before manifests were
    written): each record's hole pose (its summary's ``hole_pose``, else ``table_poses`` at
    its ``pose_index``), seed and geometry."""
    scen: dict = {}
    orders: dict = {}
    for r in records:
        X_WO = (r.get("summary") or {}).get("hole_pose")
        i = r.get("pose_index")
        if X_WO is None and i is not None and i < len(table_poses):
            X_WO = table_poses[i]
        if X_WO is None or r.get("seed") is None:
            continue
        geom = {"kind": r.get("geometry")}
        h = scenario_hash(geom, X_WO, r["seed"])
        if r.get("geometry") not in orders:
            orders[r.get("geometry")] = symmetry_order(geom)
        scen.setdefault(h, {"hash": h, "geometry": r.get("geometry"), "X_WO": list(X_WO),
                            "seed": r["seed"], "pose_index": i,
                            "symmetry_order": orders[r.get("geometry")]})
    return to_jsonable({"sweep": name, "code": "unknown", "path": path,
                        "scenarios": list(scen.values())})


def _from_results(d: Path) -> dict:
    """The manifest of a sweep directory without ``manifest.json``, from its results."""
    try:
        sweep = yaml.safe_load((d / "sweep.yaml").read_text()) or {}
    except (OSError, ValueError, yaml.YAMLError):
        sweep = {}
    poses = (sweep.get("resolved") or {}).get("table_poses") or []
    src = results_path(d)
    return manifest_from_records(sweep.get("name", d.name), read_records(src),
                                 poses, f"{d} (no {MANIFEST_FILE}: built from {src.name})")


def read_manifest(path: str | Path) -> dict:
    """A manifest from its file or its sweep directory (a directory from before manifests
    were written: from its ``results.jsonl``); :class:`HoldoutError` naming the path and the
    fix if it is missing or not a manifest."""
    p = Path(path)
    if p.is_dir() and not (p / MANIFEST_FILE).is_file() and results_path(p).is_file():
        return _from_results(p)
    if p.is_dir() or p.suffix != ".json":  # a sweep directory (present or not)
        p = p / MANIFEST_FILE
    fix = (f"run the tuning sweep (e.g. `bctoolkit ablate configs/tuning.yaml --out "
           f"{p.parent}`; it writes {MANIFEST_FILE} before its first episode), or give the "
           f"path of an existing {MANIFEST_FILE} or tuning sweep directory")
    if not p.is_file():
        raise HoldoutError(f"hold-out manifest {p} does not exist: {fix}")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise HoldoutError(f"hold-out manifest {p} is unreadable ({type(e).__name__}): "
                           f"{fix}") from None
    if not isinstance(data, dict) or not isinstance(data.get("scenarios"), list):
        raise HoldoutError(f"{p} is not a sweep manifest (no `scenarios` list): {fix}")
    for s in data["scenarios"]:
        if not (isinstance(s, dict) and len(s.get("X_WO") or []) == 3 and "seed" in s):
            raise HoldoutError(f"{p}: a scenario without X_WO = [x, y, theta] and seed: {fix}")
    data["path"] = str(p)
    return data


def _yaw_period(n_a, n_b) -> np.ndarray:
    """2π / gcd(n_a, n_b) elementwise; 2π where an order is unknown (None / 0)."""
    a = np.asarray([x or 1 for x in n_a], dtype=np.int64)
    b = np.asarray([x or 1 for x in n_b], dtype=np.int64)
    return 2 * np.pi / np.gcd(a[:, None], b[None, :])


def pose_distances(table: list[dict], tuning: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(position mm, yaw deg) distances of every table scenario (rows) to every tuning
    scenario (columns); yaw modulo the symmetry the two geometries share."""
    A = np.asarray([s["X_WO"] for s in table], dtype=np.float64).reshape(-1, 3)
    B = np.asarray([s["X_WO"] for s in tuning], dtype=np.float64).reshape(-1, 3)
    pos_mm = 1e3 * np.linalg.norm(A[:, None, :2] - B[None, :, :2], axis=2)
    period = _yaw_period([s.get("symmetry_order") for s in table],
                         [s.get("symmetry_order") for s in tuning])
    dyaw = np.mod(A[:, None, 2] - B[None, :, 2], period)
    yaw_deg = np.degrees(np.minimum(dyaw, period - dyaw))
    return pos_mm, yaw_deg


def holdout_check(table: dict, tuning: list[dict], pos_tol_mm: float = POSE_TOL_MM,
                  yaw_tol_deg: float = YAW_TOL_DEG) -> dict:
    """Whether the table manifest's scenarios are held out from the tuning manifests': the
    least position and yaw distances, the closest pair, overlapping pairs (within both
    tolerances), shared seeds, and ``passed``."""
    tab = table["scenarios"]
    tun = [dict(s, manifest=m.get("path", "?")) for m in tuning for s in m["scenarios"]]
    out: dict = {"manifests": [m.get("path", "?") for m in tuning],
                 "tuning_sweeps": [m.get("sweep", "?") for m in tuning],
                 "n_table": len(tab), "n_tuning": len(tun), "pos_tol_mm": pos_tol_mm,
                 "yaw_tol_deg": yaw_tol_deg}
    shared = sorted({s["seed"] for s in tab} & {s["seed"] for s in tun})
    out["shared_seeds"] = shared
    if not tab or not tun:
        out.update(min_pos_mm=None, min_yaw_deg=None, closest=None, overlaps=[],
                   passed=not shared)
        return to_jsonable(out)
    pos, yaw = pose_distances(tab, tun)
    near = np.argwhere((pos <= pos_tol_mm) & (yaw <= yaw_tol_deg))
    score = np.maximum(pos / pos_tol_mm, yaw / yaw_tol_deg)
    i, j = np.unravel_index(int(np.argmin(score)), score.shape)
    out.update(min_pos_mm=float(pos.min()), min_yaw_deg=float(yaw.min()),
               closest=_pair(tab[i], tun[j], pos[i, j], yaw[i, j]),
               overlaps=[_pair(tab[a], tun[b], pos[a, b], yaw[a, b]) for a, b in near[:20]],
               n_overlaps=int(len(near)))
    out["passed"] = not shared and len(near) == 0
    return to_jsonable(out)


def _pair(a: dict, b: dict, pos_mm: float, yaw_deg: float) -> dict:
    """A (table, tuning) scenario pair with its distances."""
    return {"table": {k: a.get(k) for k in ("geometry", "X_WO", "seed", "hash")},
            "tuning": {k: b.get(k) for k in ("geometry", "X_WO", "seed", "hash", "manifest")},
            "pos_mm": float(pos_mm), "yaw_deg": float(yaw_deg),
            "yaw_modulo_deg": math.degrees(2 * math.pi / math.gcd(a.get("symmetry_order") or 1,
                                                                  b.get("symmetry_order") or 1))}
