"""Drake iiwa world: construction, guarded probe and insertion wall times, old vs new timing.

Records (bench/results/world.json, the format of ``bench/_common.py``), medians after a
warm-up, on the default episode's world (``realistic`` profile: the controller-run approach
included):
- ``world_build_first`` {contact} s: the first build in the process (VTK/EGL start-up);
  ``world_build`` {contact, profile} s: building the adapter (plant, scene graph, VTK
  renderer, controller, simulator, the workspace IK checks); baseline ``plant_only``: parsing
  the iiwa SDF into a finalized plant, measured in the same run.
- ``world_probe`` {contact, profile, outcome, settings} s of wall time per guarded probe
  (IK placement, approach, settle + tare, the dip, retract), outcome top_face (force stop) /
  pocket / off_block (max displacement), settings (``SETTINGS``) ``old`` (the older world's
  timing), ``new`` (the defaults) and ``new_4ms`` (the defaults on the opt-in 4 ms step), run
  interleaved on one adapter each of the same scenario, each probe approached from the
  previous one's start; ``new*`` have baseline ``settings_old`` (same outcome, same run). Extra:
  ``sim_s`` (simulated seconds incl. the approach), ``wall_per_sim_s``, ``samples``,
  ``stop``, ``z_stop_mm`` and ``approach_error_mm`` (setpoint − tool at the descent start).
- ``world_probe_mean`` {contact, profile, settings: new | new_4ms} s: the mean over the outcomes;
  baseline the old settings' mean; ``target`` 0.15 s and ``meets_target``.
- ``world_insert`` {contact, profile, pose, settings} s per insertion (true pose: success;
  5 mm off: force stop) per settings, against ``old`` (same run).
- ``world_depth`` s per depth observation (move + VTK render 64×64 + sensor model).

Every record carries ``load_avg_1min`` (the 2-core machine is shared; wall times scale with
it). Run: ``python bench/world.py [--quick]`` (about a minute).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402
from _common import Bench, median_time  # noqa: E402

from bctoolkit.core.actions import ProbeAction  # noqa: E402
from bctoolkit.core.config import ScenarioConfig, build, validate  # noqa: E402
from bctoolkit.core.pose import compose, relative  # noqa: E402
from bctoolkit.core.task import TaskModel  # noqa: E402

HOLE = np.array([0.553, -0.004, 0.4])
PROFILE = "realistic"  # the default episode's world (configs/episode.yaml): approach included
#: the world's probe and insertion timing before the faster defaults (docs/world-gap.md)
#: settings: "old" the older world's timing (one dip speed outside the slow bands, one insertion
#: speed), "new" the defaults, "new_4ms" the defaults on the 4 ms plant step (opt-in: see
#: docs/world-gap.md, 'Probe and insertion timing')
SETTINGS = {"old": {"descent_free_speed": None, "insert": {"free_speed": None}},
            "new": {}, "new_4ms": {"physics": {"time_step": 0.004}}}
OUTCOMES = ("top_face", "pocket", "off_block")
TARGET_PROBE_S = 0.15


def make(contact: str, settings: str = "new"):
    world = {"kind": "drake_iiwa", "profile": PROFILE, "physics": {"contact": contact}}
    world = _merged(SETTINGS[settings], world)
    sc = validate(ScenarioConfig, {"hole_pose": HOLE.tolist(), "world": world})
    task = TaskModel.from_config(sc)
    return sc, task


def _merged(a: dict, b: dict) -> dict:
    """a updated by b, nested dicts merged."""
    out = dict(a)
    for k, v in b.items():
        out[k] = _merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def plant_only():
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from bctoolkit.sim.iiwa.world import MODEL_SDF

    p = MultibodyPlant(0.002)
    Parser(p).AddModels(str(MODEL_SDF))
    p.Finalize()


class LoadBench(Bench):
    """Adds the 1-minute load average to every record (the machine is shared)."""

    def record(self, *args, **kwargs):
        kwargs.setdefault("load_avg_1min", round(os.getloadavg()[0], 2))
        return super().record(*args, **kwargs)


def bench_build(b: Bench, contact: str, reps: int) -> None:
    """``world_build_first`` and ``world_build`` (baseline ``plant_only``, same run)."""
    sc, task = make(contact)
    t_plant = median_time(plant_only, repeats=reps)
    holder = {}

    def build_adapter():
        if "ad" in holder:
            holder["ad"].close()
        holder["ad"] = build("adapter", sc.world, sc, task, np.random.default_rng(0))

    t0 = time.perf_counter()
    build_adapter()
    t_cold = time.perf_counter() - t0
    b.record("world_build_first", {"contact": contact}, t_cold, "s", baseline="plant_only",
             baseline_value=t_plant)
    t_build = median_time(build_adapter, repeats=max(2, reps // 2), warmup=0)
    b.record("world_build", {"contact": contact, "profile": PROFILE}, t_build, "s",
             baseline="plant_only", baseline_value=t_plant)
    holder["ad"].close()


def _actions(task) -> dict:
    def act(offset_O):
        tool = compose(HOLE, np.asarray(offset_O, float))
        return ProbeAction.from_array(relative(task.reference, tool))

    return {"top_face": act([0.028, 0.0, 0.0]), "pocket": act([0.0, 0.0, 0.0]),
            "off_block": act([0.09, 0.0, 0.0])}


def _timed_probe(ad, a) -> tuple[float, float, object]:
    """(wall s, simulated s incl. the approach, observation) of one probe."""
    t_sim = ad.world.root.get_time()
    t0 = time.perf_counter()
    obs = ad.probe(a)
    return time.perf_counter() - t0, ad.world.root.get_time() - t_sim, obs


def bench_probes(b: Bench, contact: str, reps: int) -> None:
    """``world_probe`` per outcome and settings (interleaved on one adapter each of the same
    scenario, each probe approached from the previous one's start) and ``world_probe_mean``."""
    ads, acts = {}, {}
    for st in SETTINGS:
        sc, task = make(contact, st)
        ads[st] = build("adapter", sc.world, sc, task, np.random.default_rng(0))
        acts[st] = _actions(task)
    wall = {(st, o): [] for st in ads for o in OUTCOMES}
    last = {}
    for rep in range(reps + 1):  # the first round is the warm-up
        for st, ad in ads.items():
            for o in OUTCOMES:
                t, sim, obs = _timed_probe(ad, acts[st][o])
                if rep:
                    wall[st, o].append(t)
                last[st, o] = (sim, obs, ad.last_approach)
    med = {k: float(np.median(v)) for k, v in wall.items()}
    for o in OUTCOMES:
        for st in ads:
            sim, obs, appr = last[st, o]
            extra = {"sim_s": sim, "wall_per_sim_s": med[st, o] / sim, "samples": len(obs.t),
                     "stop": obs.stop_reason.name, "z_stop_mm": float(obs.X_WT[-1, 2, 3] * 1e3),
                     "approach_error_mm": (None if appr is None
                                           else float(np.linalg.norm(appr["error"]) * 1e3))}
            base = {} if st == "old" else {"baseline": "settings_old",
                                           "baseline_value": med["old", o]}
            b.record("world_probe", {"contact": contact, "profile": PROFILE, "outcome": o,
                                     "settings": st}, med[st, o], "s", **base, **extra)
    mean = {st: float(np.mean([med[st, o] for o in OUTCOMES])) for st in ads}
    for st in ("new", "new_4ms"):
        b.record("world_probe_mean", {"contact": contact, "profile": PROFILE, "settings": st},
                 mean[st], "s", baseline="settings_old", baseline_value=mean["old"],
                 target=TARGET_PROBE_S, meets_target=bool(mean[st] <= TARGET_PROBE_S))
    bench_insert(b, contact, ads, max(2, reps // 2))
    t_depth = median_time(ads["new"].observe_depth, repeats=reps)
    b.record("world_depth", {"contact": contact, "size": "64x64"}, t_depth, "s")
    for ad in ads.values():
        ad.close()


def bench_insert(b: Bench, contact: str, ads: dict, reps: int) -> None:
    """``world_insert`` per pose (true: success; 5 mm off: force stop) and settings."""
    for pose_name, pose in (("true", HOLE), ("5mm_off", HOLE + [0.005, 0, 0])):
        t, res = {}, {}
        for st, ad in ads.items():
            def ins(ad=ad, st=st, res=res, pose=pose):
                res[st] = ad.insert(pose)

            t[st] = median_time(ins, repeats=reps)
        for st in ads:
            base = {} if st == "old" else {"baseline": "settings_old",
                                           "baseline_value": t["old"]}
            r = res[st]
            b.record("world_insert", {"contact": contact, "profile": PROFILE, "pose": pose_name,
                                      "settings": st}, t[st], "s", **base,
                     success=bool(r.success), reason=r.reason, sim_s=float(r.duration),
                     max_force=float(r.max_force), wall_per_sim_s=t[st] / float(r.duration))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    reps = 2 if args.quick else 5
    b = LoadBench("world")
    for contact in (["hydroelastic"] if args.quick else ["hydroelastic", "point"]):
        bench_build(b, contact, reps)
        bench_probes(b, contact, reps)
    b.write()


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.1f} s")
