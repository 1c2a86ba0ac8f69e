name: table1_small
base: episode.yaml
episode:
  estimator:
    kind: smc
    num_particles: 1000
    mh_sweeps: 5
  vision:
    frames: 3
  budget:
    probes: 6
variants:
  BC-IG:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
  BC-MAP:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: map
  BC-TS:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: thompson
  Man-UKF:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
  GTSAM:
    estimator:
      kind: gtsam
    policy:
      kind: map
  BCv-SMC:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    vision_only: true
  BCv-PF:
    estimator:
      kind: pf
      num_particles: 1000
    vision_only: true
  ICP:
    estimator:
      kind: ransac_icp
    vision_only: true
  KISS-ICP:
    estimator:
      kind: kiss_icp
    vision_only: true
geometries:
- rectangle
- ellipse
- rectangle_teeth
- ellipse_teeth
- arch
poses:
  count: 4
  seed: 2026
  half_xy: null
  half_theta: 3.141592653589793
  explicit: null
seeds:
- 0
- 1
executor:
  kind: local
  workers: 2
  start_method: spawn
  threads_per_worker: 1
  max_crashes: 1
record: false
figures: false
particles_k: 64
keep_episode_dirs: true
plugin_modules: []
retry_failed: true
episode_timeout_s: 1800.0
protocol:
  tuning:
    pose_seed: 7
    count: 10
    seeds:
    - 100
    - 101
    - 102
    note: Use configs/tuning.yaml (these poses and seeds) for any parameter search.
report:
  ours: BC-IG
  vision_baseline: BCv-SMC
  parametric: Man-UKF
  others:
  - GTSAM
  - ICP
  - KISS-ICP
  map_variant: BC-MAP
  example_geometry: ellipse_teeth
  insert_target: 0.9
  reduction_target: 0.3
  probes_threshold_mm: 1.0
  belief_steps: null
resolved:
  table_poses:
  - - 0.542294
    - 0.003358
    - -0.205659
  - - 0.546892
    - -0.003482
    - 1.82538
  - - 0.559723
    - -0.007744
    - 0.959975
  - - 0.545159
    - 0.011207
    - 2.637996
  tuning_poses:
  - - 0.553002
    - 0.009533
    - 1.732184
  - - 0.543405
    - -0.004796
    - 2.347106
  - - 0.538126
    - 0.007709
    - 1.866542
  - - 0.54923
    - -0.004727
    - -1.392193
  - - 0.544117
    - -0.001318
    - 0.028578
  - - 0.551284
    - 0.011892
    - 1.838849
  - - 0.552932
    - 0.011735
    - -1.788768
  - - 0.541845
    - 0.002701
    - -2.865497
  - - 0.538856
    - 0.000357
    - -0.212334
  - - 0.560012
    - 0.003101
    - 0.088704
  methods:
  - BC-IG
  - BC-MAP
  - BC-TS
  - Man-UKF
  - GTSAM
  - BCv-SMC
  - BCv-PF
  - ICP
  - KISS-ICP
  vision_only:
  - BCv-SMC
  - BCv-PF
  - ICP
  - KISS-ICP
  num_jobs: 360
