# The measured effect of Alg. 1 line 6 (policy.ig_depth: the end-of-probe depth image in IG's
# predicted weights) and its cost, on the SUBSET of the tuning set that
# tuning_paper_deviations.yaml uses: 5 geometries x the first 4 tuning poses (pose seed 7) x
# seed 100 = 20 scenarios, the same budgets (N = 600, gamma = 3 frames, 5 MH sweeps, 4 probes).
# Both variants observe the depth image at each probe's stop (depth_at_probe_end: true, as the
# paper's eq. 4), so the only difference is whether IG predicts it:
#   nice -n 15 bctoolkit ablate configs/tuning_ig_depth.yaml --out runs/ig_depth
#   python examples/paper_deviations.py runs/ig_depth/results.jsonl --all-pairs
name: tuning_ig_depth
base: episode.yaml
episode:
  estimator: {kind: smc, num_particles: 600, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 4}
  scenario: {world: {depth_at_probe_end: true}}
variants:
  BC-IG: {policy: {kind: info_gain, ig_depth: false}}
  on:ig_depth: {policy: {kind: info_gain, ig_depth: true}}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 4, seed: 7}
seeds: [100]
executor: {kind: local, workers: 1}
protocol:
  tuning:
    pose_seed: 7
    count: 4
    seeds: [100]
    note: "A subset of the tuning set (configs/tuning.yaml): its report says 'not disjoint' on purpose."
report:
  ours: on:ig_depth
  vision_baseline: BC-IG
  parametric: BC-IG
  others: []
  map_variant: BC-IG
