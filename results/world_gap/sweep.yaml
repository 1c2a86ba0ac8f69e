name: world-gap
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
  BC-IG@ideal:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
  Man-UKF@ideal:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
  GTSAM@ideal:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
  ICP@ideal:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
  BC-IG@nominal:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: nominal
  Man-UKF@nominal:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: nominal
  GTSAM@nominal:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: nominal
  ICP@nominal:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: nominal
  BC-IG@realistic:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: realistic
  Man-UKF@realistic:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: realistic
  GTSAM@realistic:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: realistic
  ICP@realistic:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: realistic
  BC-IG@depth_noise:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        depth_noise:
          enabled: true
  Man-UKF@depth_noise:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        depth_noise:
          enabled: true
  GTSAM@depth_noise:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        depth_noise:
          enabled: true
  ICP@depth_noise:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        depth_noise:
          enabled: true
  BC-IG@hand_eye:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        hand_eye:
          enabled: true
  Man-UKF@hand_eye:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        hand_eye:
          enabled: true
  GTSAM@hand_eye:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        hand_eye:
          enabled: true
  ICP@hand_eye:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        hand_eye:
          enabled: true
  BC-IG@ft_noise:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        ft_noise:
          enabled: true
        encoder_noise:
          enabled: true
  Man-UKF@ft_noise:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        ft_noise:
          enabled: true
        encoder_noise:
          enabled: true
  GTSAM@ft_noise:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        ft_noise:
          enabled: true
        encoder_noise:
          enabled: true
  ICP@ft_noise:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        ft_noise:
          enabled: true
        encoder_noise:
          enabled: true
  BC-IG@parts:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        as_built:
          parts:
            enabled: true
  Man-UKF@parts:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          parts:
            enabled: true
  GTSAM@parts:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          parts:
            enabled: true
  ICP@parts:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        as_built:
          parts:
            enabled: true
  BC-IG@camera:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        as_built:
          camera:
            enabled: true
  Man-UKF@camera:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          camera:
            enabled: true
  GTSAM@camera:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          camera:
            enabled: true
  ICP@camera:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        as_built:
          camera:
            enabled: true
  BC-IG@mount:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        as_built:
          mount:
            enabled: true
  Man-UKF@mount:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          mount:
            enabled: true
  GTSAM@mount:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          mount:
            enabled: true
  ICP@mount:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        as_built:
          mount:
            enabled: true
  BC-IG@kinematics:
    estimator:
      kind: smc
      num_particles: 1000
      mh_sweeps: 5
    policy:
      kind: info_gain
    scenario:
      world:
        profile: ideal
        as_built:
          kinematics:
            enabled: true
  Man-UKF@kinematics:
    estimator:
      kind: manifold_ukf
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          kinematics:
            enabled: true
  GTSAM@kinematics:
    estimator:
      kind: gtsam
    policy:
      kind: map
    scenario:
      world:
        profile: ideal
        as_built:
          kinematics:
            enabled: true
  ICP@kinematics:
    estimator:
      kind: ransac_icp
    vision_only: true
    scenario:
      world:
        profile: ideal
        as_built:
          kinematics:
            enabled: true
geometries:
- rectangle
- ellipse
- rectangle_teeth
- ellipse_teeth
- arch
poses:
  count: 1
  seed: 7
  half_xy: null
  half_theta: 3.141592653589793
  explicit: null
seeds:
- 100
executor:
  kind: local
  workers: 1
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
    count: 1
    seeds:
    - 100
    note: 'A subset of the tuning set (configs/tuning.yaml): its report says ''not
      disjoint''.'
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
  - - 0.553002
    - 0.009533
    - 1.732184
  tuning_poses:
  - - 0.553002
    - 0.009533
    - 1.732184
  methods:
  - BC-IG@ideal
  - Man-UKF@ideal
  - GTSAM@ideal
  - ICP@ideal
  - BC-IG@nominal
  - Man-UKF@nominal
  - GTSAM@nominal
  - ICP@nominal
  - BC-IG@realistic
  - Man-UKF@realistic
  - GTSAM@realistic
  - ICP@realistic
  - BC-IG@depth_noise
  - Man-UKF@depth_noise
  - GTSAM@depth_noise
  - ICP@depth_noise
  - BC-IG@hand_eye
  - Man-UKF@hand_eye
  - GTSAM@hand_eye
  - ICP@hand_eye
  - BC-IG@ft_noise
  - Man-UKF@ft_noise
  - GTSAM@ft_noise
  - ICP@ft_noise
  - BC-IG@parts
  - Man-UKF@parts
  - GTSAM@parts
  - ICP@parts
  - BC-IG@camera
  - Man-UKF@camera
  - GTSAM@camera
  - ICP@camera
  - BC-IG@mount
  - Man-UKF@mount
  - GTSAM@mount
  - ICP@mount
  - BC-IG@kinematics
  - Man-UKF@kinematics
  - GTSAM@kinematics
  - ICP@kinematics
  vision_only:
  - ICP@ideal
  - ICP@nominal
  - ICP@realistic
  - ICP@depth_noise
  - ICP@hand_eye
  - ICP@ft_noise
  - ICP@parts
  - ICP@camera
  - ICP@mount
  - ICP@kinematics
  num_jobs: 200
