"""Shared benchmark helpers: machine info, timing medians, JSON records.

A record is {name, params, value, unit, baseline, baseline_value, ratio, **extra}; a results
file is {"machine": ..., "records": [...]}.

Usage in bench/<name>.py::

    from _common import Bench
    b = Bench("depth_likelihood")
    b.record("depth_likelihood", {"renderer": "batched", "N": 1024}, value, "evals/s",
             baseline="vtk", baseline_value=vtk_value)
    b.write()   # bench/results/depth_likelihood.json + a table on stdout
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
PACKAGES = ("numpy", "scipy", "drake", "gtsam", "open3d", "filterpy", "kiss-icp", "moderngl",
            "trimesh", "shapely", "ray", "bctoolkit")


def machine() -> dict:
    pk = {}
    for p in PACKAGES:
        try:
            pk[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            pass
    return {"cpus": os.cpu_count(), "python": sys.version.split()[0],
            "platform": platform.platform(), "packages": pk}


def median_time(fn, repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time [s] of fn() over ``repeats`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return ts[len(ts) // 2]


class Bench:
    def __init__(self, name: str):
        self.name = name
        self.records: list[dict] = []

    def record(self, name: str, params: dict, value: float, unit: str,
               baseline: str | None = None, baseline_value: float | None = None, **extra) -> dict:
        ratio = (value / baseline_value) if (baseline_value not in (None, 0)) else None
        r = {"name": name, "params": params, "value": float(value), "unit": unit,
             "baseline": baseline,
             "baseline_value": None if baseline_value is None else float(baseline_value),
             "ratio": None if ratio is None else float(ratio)}
        r.update(extra)
        self.records.append(r)
        return r

    def write(self) -> Path:
        RESULTS.mkdir(parents=True, exist_ok=True)
        p = RESULTS / f"{self.name}.json"
        p.write_text(json.dumps({"machine": machine(), "records": self.records}, indent=2))
        print(f"{'name':<24} {'params':<48} {'value':>12} {'unit':<12} {'ratio':>8}")
        for r in self.records:
            ratio = "" if r["ratio"] is None else f"{r['ratio']:.2f}"
            print(f"{r['name']:<24} {json.dumps(r['params']):<48} {r['value']:>12.4g} "
                  f"{r['unit']:<12} {ratio:>8}")
        print(f"wrote {p}")
        return p
