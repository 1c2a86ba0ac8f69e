# The paper's simulation protocol (Table I, Fig. 4-6): 5 geometries x 20 hole poses x 5
# inference seeds for every method, on the realistic Drake world. 12 variants x 500 scenarios
# = 6,000 jobs: 11 runnable methods (5,500 episodes) and FoundationPose, which refuses without
# CUDA and its weights (500 "not run" records: its row reads "not run"). Meant for a Ray
# cluster or a long local run (resumable: rerun the same command to continue).
#   bctoolkit ablate configs/tuning.yaml --out runs/tuning      # the tuning set, first
#   bctoolkit ablate configs/table1.yaml --executor ray --address auto --out runs/table1
#   bctoolkit ablate configs/table1.yaml --out runs/table1            # local process pool
# The report checks the hold-out against the tuning run's manifest (results/tuning, below);
# another tuning directory: --set 'protocol.tuning_manifests=[DIR]' (or `bctoolkit report
# runs/table1 --holdout DIR`).
name: table1
base: episode.yaml
episode:
  scenario: {world: {kind: drake_iiwa, profile: realistic}}
  # the particle budget of the tuning and validation sweeps (configs/tuning.yaml)
  estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 12}   # cap; stop.rule (episode.yaml) decides
variants:
  # vision + contact
  BC-IG:    {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}}
  BC-IG (paper): {preset: presets/paper.yaml, estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}}   # the paper as written
  BC-MAP:   {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: map}}
  BC-TS:    {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: thompson}}
  Man-UKF:  {estimator: {kind: manifold_ukf}, policy: {kind: map}}
  GTSAM:    {estimator: {kind: gtsam}, policy: {kind: map}}
  # vision only (the vision phase, then insertion at the vision estimate)
  BCv-SMC:  {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, vision_only: true}
  BCv-PF:   {estimator: {kind: pf}, vision_only: true}
  RANSAC+ICP: {estimator: {kind: ransac_icp}, vision_only: true}   # the paper's ICP baseline
  Planar ICP: {estimator: {kind: planar_icp}, vision_only: true}   # multi-start planar ICP
  KISS-ICP: {estimator: {kind: kiss_icp}, vision_only: true}
  # FoundationPose needs CUDA and its weights: it refuses here and its row reads "not run"
  FP:       {estimator: {kind: foundationpose}, vision_only: true}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 20, seed: 2026}
seeds: [0, 1, 2, 3, 4]
executor: {kind: local}
record: false
# results.jsonl keeps per-step errors only (4 significant digits): the step log is about a
# third, each record about 60 %, of the full one; the episode directories keep the rest
step_log: compact
protocol:
  tuning:
    pose_seed: 7
    count: 10
    seeds: [100, 101, 102]
    note: "Use configs/tuning.yaml (these poses and seeds) for any parameter search."
  # relative to this file: the committed tuning run (results/tuning, configs/tuning.yaml's 150
  # scenarios); add your own tuning run's directory here (or --holdout DIR) if you tune again
  tuning_manifests: [../results/tuning/manifest.json]
report:
  ours: BC-IG
  vision_baseline: BCv-SMC
  parametric: Man-UKF
  others: [GTSAM, RANSAC+ICP, Planar ICP, KISS-ICP, BCv-PF]
  map_variant: BC-MAP
  example_geometry: ellipse_teeth
