# `make demo`: a small end-to-end sweep and its report, a few minutes on 2 cores
# (see docs/decisions.md, 'Demo sweep: 18 episodes').
# BC-IG (SMC + information-gain probing) vs BCv-SMC (the same SMC, vision only) vs Man-UKF
# on the two visually ambiguous geometries, 3 hole poses, 1 inference seed: 18 episodes.
#   bctoolkit ablate configs/demo.yaml --out runs/demo    -> runs/demo/report.md
name: demo
base: episode.yaml
episode:
  estimator: {kind: smc, num_particles: 800, mh_sweeps: 4}
  vision: {frames: 2}
  budget: {probes: 5}
variants:
  BC-IG:   {estimator: {kind: smc, num_particles: 800, mh_sweeps: 4}, policy: {kind: info_gain}}
  BCv-SMC: {estimator: {kind: smc, num_particles: 800, mh_sweeps: 4}, vision_only: true}
  Man-UKF: {estimator: {kind: manifold_ukf}, policy: {kind: map}}
geometries: [rectangle_teeth, ellipse_teeth]
poses: {count: 3, seed: 2026}
seeds: [0]
executor: {kind: local, workers: 2}
record: false
protocol:
  tuning: {pose_seed: 7, count: 10, seeds: [100, 101, 102]}
report:
  example_geometry: rectangle_teeth
