name: validation
base: ../../configs/episode.yaml   # as run: the configs/episode.yaml of the code commit in report.md
episode:
  estimator:
    kind: smc
    num_particles: 1000
    mh_sweeps: 5
  vision:
    frames: 3
  budget:
    probes: 12
variants:
  BC-IG:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
  BC-IG-old:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
      sampler: sir
    policy:
      kind: info_gain
      candidates:
        source: local
    stop:
      rule: policy
    budget:
      probes: 6
  GTSAM:
    estimator:
      kind: gtsam
    policy:
      kind: map
  Man-UKF:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
geometries:
- rectangle
- ellipse
- rectangle_teeth
- ellipse_teeth
- arch
poses:
  count: 3
  seed: 31337
  half_xy: null
  half_theta: 3.141592653589793
  explicit: null
seeds:
- 600
- 601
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
    count: 5
    seeds:
    - 100
    - 101
    - 102
    note: ''
report:
  ours: BC-IG
  vision_baseline: BCv-SMC
  parametric: Man-UKF
  others:
  - GTSAM
  - ICP
  map_variant: BC-MAP
  example_geometry: null
  insert_target: 0.9
  reduction_target: 0.3
  probes_threshold_mm: 2.0
  belief_steps: null
resolved:
  table_poses:
  - - 0.54659
    - 0.008413
    - -2.739835
  - - 0.554831
    - -0.004103
    - -0.574898
  - - 0.538611
    - -0.001647
    - 0.013027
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
  methods:
  - BC-IG
  - BC-IG-old
  - GTSAM
  - Man-UKF
  vision_only: []
  num_jobs: 120
