"""Drake iiwa world: construction, guarded probe and insertion wall times.

Records (bench/results/world.json, the format of ``bench/_common.py``), medians after a
warm-up:
- ``world_build_first`` {contact} s: the first build in the process (VTK/EGL start-up);
  ``world_build`` {contact} s: building the adapter (plant, scene graph, VTK renderer,
  controller, simulator); baseline ``plant_only``: parsing the iiwa SDF into a finalized plant,
  measured in the same run.
- ``world_probe`` {contact (hydroelastic: the default world), outcome} s of wall time per
  guarded probe (IK move, 20 ms settle + tare, the dip, retract), outcome top_face (force
  stop) / pocket (max displacement); baseline ``off_block``: the same probe in free space (no
  contact), same run. Extra: ``sim_s`` (the
  simulated seconds of the dip) and ``wall_per_sim_s``.
- ``world_insert`` {contact, pose} s per insertion (true pose: success; 5 mm off: force stop);
  baseline ``world_probe`` off_block.
- ``world_depth`` s per depth observation (move + VTK render 64×64 + sensor model).

Every record carries ``load_avg_1min`` (the 2-core machine is shared; wall times scale with
it). Targets: probe < 0.5 s, build < 5 s. Run: ``python bench/world.py [--quick]``.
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


def make(contact: str):
    world = {"kind": "drake_iiwa", "physics": {"contact": contact}}
    sc = validate(ScenarioConfig, {"hole_pose": HOLE.tolist(), "world": world})
    task = TaskModel.from_config(sc)
    return sc, task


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


def bench_world(b: Bench, contact: str, reps: int) -> None:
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
    b.record("world_build", {"contact": contact}, t_build, "s", baseline="plant_only",
             baseline_value=t_plant)
    ad = holder["ad"]

    def act(offset_O):
        tool = compose(HOLE, np.asarray(offset_O, float))
        return ProbeAction.from_array(relative(task.reference, tool))

    actions = {"top_face": act([0.028, 0.0, 0.0]), "pocket": act([0.0, 0.0, 0.0]),
               "off_block": act([0.09, 0.0, 0.0])}
    times, sims = {}, {}
    for name in ("off_block", "top_face", "pocket"):
        last = {}

        def run(a=actions[name], last=last):
            last["obs"] = ad.probe(a)

        times[name] = median_time(run, repeats=reps)
        sims[name] = float(last["obs"].t[-1])
    for name in ("top_face", "pocket", "off_block"):
        b.record("world_probe", {"contact": contact, "outcome": name}, times[name], "s",
                 baseline="off_block", baseline_value=times["off_block"], sim_s=sims[name],
                 wall_per_sim_s=times[name] / max(sims[name], 1e-9))
    for pose_name, pose in (("true", HOLE), ("5mm_off", HOLE + [0.005, 0, 0])):
        res = {}

        def ins(pose=pose, res=res):
            res["r"] = ad.insert(pose)

        t = median_time(ins, repeats=max(2, reps // 2))
        b.record("world_insert", {"contact": contact, "pose": pose_name}, t, "s",
                 baseline="world_probe_off_block", baseline_value=times["off_block"],
                 success=bool(res["r"].success), sim_s=float(res["r"].duration),
                 wall_per_sim_s=t / max(float(res["r"].duration), 1e-9))
    t_depth = median_time(ad.observe_depth, repeats=reps)
    b.record("world_depth", {"contact": contact, "size": "64x64"}, t_depth, "s")
    ad.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    reps = 2 if args.quick else 5
    b = LoadBench("world")
    for contact in (["hydroelastic"] if args.quick else ["hydroelastic", "point"]):
        bench_world(b, contact, reps)
    b.write()


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.1f} s")
