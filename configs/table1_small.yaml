# A reduced Table I sweep that finishes in well under an hour on this shared 2-core machine:
# 5 geometries x 4 hole poses x 2 inference seeds x 11 methods = 440 episodes, with smaller
# particle and probe budgets than the paper (N = 1000, γ = 3 frames, 6 probes).
# The committed results/table1_small/ report comes from this file.
#   bctoolkit ablate configs/table1_small.yaml --out runs/table1_small
name: table1_small
base: episode.yaml
episode:
  scenario: {world: {kind: drake_iiwa, profile: realistic}}
  estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 12}   # cap; stop.rule (episode.yaml) decides
variants:
  BC-IG:    {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}}
  BC-IG (paper): {preset: presets/paper.yaml, estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}}
  BC-MAP:   {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: map}}
  BC-TS:    {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: thompson}}
  Man-UKF:  {estimator: {kind: manifold_ukf}, policy: {kind: map}}
  GTSAM:    {estimator: {kind: gtsam}, policy: {kind: map}}
  BCv-SMC:  {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, vision_only: true}
  BCv-PF:   {estimator: {kind: pf, num_particles: 1000}, vision_only: true}
  RANSAC+ICP: {estimator: {kind: ransac_icp}, vision_only: true}   # the paper's ICP baseline
  Planar ICP: {estimator: {kind: planar_icp}, vision_only: true}   # multi-start planar ICP
  KISS-ICP: {estimator: {kind: kiss_icp}, vision_only: true}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 4, seed: 2026}
seeds: [0, 1]
executor: {kind: local, workers: 2}
record: false
protocol:
  tuning:
    pose_seed: 7
    count: 10
    seeds: [100, 101, 102]
    note: "Use configs/tuning.yaml (these poses and seeds) for any parameter search."
  # the committed tuning run's scenarios (results/tuning); the report's hold-out check reads it
  tuning_manifests: [../results/tuning/manifest.json]
report:
  ours: BC-IG
  vision_baseline: BCv-SMC
  parametric: Man-UKF
  others: [GTSAM, RANSAC+ICP, Planar ICP, KISS-ICP]
  map_variant: BC-MAP
  example_geometry: ellipse_teeth
  # why 1 mm: see docs/decisions.md, 'Report: Fig. 6 counts probes to 1 mm in table1_small'
  probes_threshold_mm: 1.0
