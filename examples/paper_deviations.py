"""Measured effect of each deviation from the paper: paired differences against a reference
method on the same scenarios, from a sweep's ``results.jsonl``.

For every method m other than the reference (default ``BC-IG``) and every scenario
(geometry, pose index, seed) that every method finished (``--all-pairs``: that m and the
reference finished): ΔADD-S = ADD-S(m) - ADD-S(ref) [mm] and
Δinsertion = inserted(m) - inserted(ref) (0/1). Prints the mean of each with a paired
bootstrap 95 % interval (the scenarios resampled with replacement, percentile interval) as a
Markdown table, and writes it as JSON beside the results (``paper_deviations.json``).

Run: ``python examples/paper_deviations.py runs/paper_deviations/results.jsonl [--ref BC-IG]``
(the sweep: configs/tuning_paper_deviations.yaml).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bctoolkit.experiments.store import latest_by_key, read_records


def paired_bootstrap(d: np.ndarray, rng: np.random.Generator, n_boot: int = 10000,
                     level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lo, hi) of paired differences d (n,): the mean and the percentile interval of
    the means of ``n_boot`` resamples of the n pairs with replacement."""
    d = np.asarray(d, dtype=np.float64)
    idx = rng.integers(0, len(d), size=(n_boot, len(d)))
    means = d[idx].mean(axis=1)
    a = (1.0 - level) / 2.0
    return float(d.mean()), float(np.quantile(means, a)), float(np.quantile(means, 1.0 - a))


def scenario_table(records: list[dict]) -> dict[str, dict[tuple, tuple[float, float]]]:
    """method -> {(geometry, pose index, seed): (ADD-S [mm], inserted 0/1)} of the ok records."""
    out: dict[str, dict[tuple, tuple[float, float]]] = {}
    for r in records:
        if r.get("status") != "ok":
            continue
        s = r["summary"]
        key = (r["geometry"], r["pose_index"], r["seed"])
        out.setdefault(r["method"], {})[key] = (1e3 * float(s["add_s_m"]),
                                                float(bool(s.get("inserted"))))
    return out


def deviation_effects(records: list[dict], ref: str = "BC-IG", seed: int = 0,
                      complete: bool = True) -> list[dict]:
    """One row per method: n paired scenarios, the reference's and the method's mean ADD-S,
    ΔADD-S and Δinsertion with paired bootstrap 95 % intervals. ``complete``: only the
    scenarios every method finished (all rows on the same scenarios); else each method's
    scenarios shared with the reference."""
    table = scenario_table(records)
    if ref not in table:
        raise SystemExit(f"reference method {ref!r} has no finished episode; methods: "
                         f"{sorted(table)}")
    common = set.intersection(*(set(v) for v in table.values()))
    rows = []
    for m in table:
        if m == ref:
            continue
        keys = sorted(common if complete else set(table[m]) & set(table[ref]))
        if not keys:
            continue
        a = np.array([table[m][k] for k in keys])
        b = np.array([table[ref][k] for k in keys])
        rng = np.random.default_rng(seed)
        dadd = paired_bootstrap(a[:, 0] - b[:, 0], rng)
        dins = paired_bootstrap(a[:, 1] - b[:, 1], rng)
        rows.append({"method": m, "n": len(keys), "ref_add_s_mm": float(b[:, 0].mean()),
                     "add_s_mm": float(a[:, 0].mean()), "d_add_s_mm": dadd,
                     "ref_insert": float(b[:, 1].mean()), "insert": float(a[:, 1].mean()),
                     "d_insert": dins})
    return rows


def markdown(rows: list[dict], ref: str) -> str:
    head = (f"| method | n | ADD-S (mm) | ΔADD-S vs {ref} (mm) [95 % CI] | insertion "
            f"| Δinsertion [95 % CI] |\n|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        m, lo, hi = r["d_add_s_mm"]
        im, ilo, ihi = r["d_insert"]
        lines.append(f"| {r['method']} | {r['n']} | {r['add_s_mm']:.2f} (ref "
                     f"{r['ref_add_s_mm']:.2f}) | {m:+.2f} [{lo:+.2f}, {hi:+.2f}] | "
                     f"{r['insert']:.2f} (ref {r['ref_insert']:.2f}) | "
                     f"{im:+.2f} [{ilo:+.2f}, {ihi:+.2f}] |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="a sweep's results.jsonl")
    ap.add_argument("--ref", default="BC-IG", help="reference method (default BC-IG)")
    ap.add_argument("--all-pairs", action="store_true",
                    help="pair each method on its own scenarios shared with the reference, not "
                         "only on the scenarios every method finished")
    ap.add_argument("--exclude", nargs="*", default=[],
                    help="methods left out (e.g. one stopped early, so that it does not shrink "
                         "the complete scenarios)")
    args = ap.parse_args(argv)
    records = [r for r in latest_by_key(read_records(args.results)).values()
               if r.get("method") not in set(args.exclude)]
    rows = deviation_effects(records, args.ref, complete=not args.all_pairs)
    print(markdown(rows, args.ref))
    out = args.results.with_name("paper_deviations.json")
    out.write_text(json.dumps({"ref": args.ref, "rows": rows}, indent=1))
    print(f"written to {out}")
    return rows


if __name__ == "__main__":
    main()
