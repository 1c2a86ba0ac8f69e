name: table1
base: episode.yaml
episode:
  scenario:
    world:
      kind: drake_iiwa
      profile: realistic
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
  BC-IG (paper):
    preset: presets/paper.yaml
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
    vision_only: true
  RANSAC+ICP:
    estimator:
      kind: ransac_icp
    vision_only: true
  Planar ICP:
    estimator:
      kind: planar_icp
    vision_only: true
  KISS-ICP:
    estimator:
      kind: kiss_icp
    vision_only: true
  FP:
    estimator:
      kind: foundationpose
    vision_only: true
geometries:
- rectangle
- ellipse
- rectangle_teeth
- ellipse_teeth
- arch
poses:
  count: 20
  seed: 2026
  half_xy: null
  half_theta: 3.141592653589793
  explicit: null
seeds:
- 0
- 1
- 2
- 3
- 4
executor:
  kind: local
  workers: 2
  start_method: spawn
  threads_per_worker: 1
  max_crashes: 1
record: false
figures: false
particles_k: 64
step_log: compact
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
  tuning_manifests:
  - ../results/tuning/manifest.json
report:
  ours: BC-IG
  vision_baseline: BCv-SMC
  parametric: Man-UKF
  others:
  - GTSAM
  - RANSAC+ICP
  - Planar ICP
  - KISS-ICP
  - BCv-PF
  map_variant: BC-MAP
  paper_variant: BC-IG (paper)
  example_geometry: ellipse_teeth
  insert_target: 0.9
  reduction_target: 0.3
  probes_threshold_mm: 2.0
  belief_steps: null
  confidence: 0.95
  bootstrap_resamples: 9999
  bootstrap_seed: 0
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
  - - 0.553261
    - 0.006066
    - 0.095213
  - - 0.557821
    - -0.001239
    - -1.012771
  - - 0.54467
    - -0.006568
    - 0.162212
  - - 0.548342
    - 0.003916
    - -3.060914
  - - 0.548745
    - -0.003236
    - -1.913873
  - - 0.552277
    - -0.001552
    - -1.25669
  - - 0.543026
    - 0.008991
    - 1.869011
  - - 0.552561
    - -0.003718
    - 2.807452
  - - 0.551521
    - -0.001614
    - 2.516099
  - - 0.545664
    - 0.004704
    - -1.169801
  - - 0.544277
    - 0.00482
    - -1.709705
  - - 0.549835
    - 0.001921
    - -1.954659
  - - 0.55555
    - 0.001164
    - 0.763427
  - - 0.546931
    - -0.001915
    - -0.032486
  - - 0.549279
    - 0.004215
    - 0.484921
  - - 0.54799
    - -0.011957
    - 1.847452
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
  - BC-IG (paper)
  - BC-MAP
  - BC-TS
  - Man-UKF
  - GTSAM
  - BCv-SMC
  - BCv-PF
  - RANSAC+ICP
  - Planar ICP
  - KISS-ICP
  - FP
  vision_only:
  - BCv-SMC
  - BCv-PF
  - RANSAC+ICP
  - Planar ICP
  - KISS-ICP
  - FP
  num_jobs: 6000
  method_configs:
    BC-IG:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: smc
        num_particles: 1000
        num_particles_contact: null
        alpha: 0.2
        alpha_contact: 0.02
        kernel_sigma:
        - 0.001
        - 0.001
        - 0.03
        kernel_sigma_contact:
        - 0.0005
        - 0.0005
        - 0.01
        resampling: systematic
        resample_when: always
        ess_threshold: 0.5
        weight_correction: true
        point_estimate: mode_mean
        mode_bandwidth:
        - 0.001
        - 0.001
        - 0.05
        mode_radius:
        - 0.002
        - 0.002
        - 0.2
        beta_depth: 32.0
        beta_contact: 1.0
        step_prior: smoothed
        contact_target: recursive
        depth_likelihood:
          kind: depth
        joint_likelihood:
          kind: joint
        insertion_likelihood:
          kind: insertion
        insertion_candidates: 16
        insertion_particles: 256
        mh_sweeps: 5
        mh_sweeps_contact: 0
        mh_step:
        - 0.0005
        - 0.0005
        - 0.01
        mh_target: posterior
        mh_jump_prob: 0.2
        mh_yaw_jumps:
        - 1.5707963267948966
        - 3.141592653589793
        - -1.5707963267948966
        mh_sweeps_insertion: 5
        sampler: tempered
        ess_target: 0.5
        tempered_sweeps: 5
        tempered_sweeps_contact: 3
        tempered_sweeps_intermediate: 2
        vision_offset: true
        hand_eye_sigma_translation: 0.003
        hand_eye_sigma_rotation: 0.01
        height_offset: true
        height_sigma: 0.002
        contact_proposal: false
        contact_proposal_seeds: 16
        contact_proposal_share: 0.1
        contact_proposal_sigma:
        - 0.001
        - 0.001
        - 0.02
        tempered_min_step:
        - 2.0e-05
        - 2.0e-05
        - 0.0005
        independent_prob: 0.6
        tempered_max_stages: 100
        mh_delayed: true
        jump_group: near_symmetry
        near_symmetry_rtol: 0.25
        registration_proposal: false
        registration_share: 0.1
        registration_share_initial: 0.0
        registration_sigma:
        - 0.002
        - 0.002
        - 0.05
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 12
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: BC-IG
    BC-IG (paper):
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: true
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: smc
        num_particles: 1000
        num_particles_contact: null
        alpha: 0.2
        alpha_contact: 0.02
        kernel_sigma:
        - 0.001
        - 0.001
        - 0.03
        kernel_sigma_contact:
        - 0.0005
        - 0.0005
        - 0.01
        resampling: systematic
        resample_when: always
        ess_threshold: 0.5
        weight_correction: true
        point_estimate: mean
        mode_bandwidth:
        - 0.001
        - 0.001
        - 0.05
        mode_radius:
        - 0.002
        - 0.002
        - 0.2
        beta_depth: 1.0
        beta_contact: 1.0
        step_prior: p0
        contact_target: recursive
        depth_likelihood:
          kind: depth
        joint_likelihood:
          kind: joint
          use_contact: true
          use_depth: true
          use_trajectory: true
          w_contact: 1.0
          w_depth: 1.0
          w_trajectory: 1.0
          contact_mode: centroid
          sigma_c: 0.7071067811865476
          d_max: 1.0
          p_out: 0.0
          slip_overhang: null
          evidence:
            sigma_rho: 1.0
        insertion_likelihood:
          kind: insertion
        insertion_candidates: 16
        insertion_particles: 256
        mh_sweeps: 5
        mh_sweeps_contact: 0
        mh_step:
        - 0.0005
        - 0.0005
        - 0.01
        mh_target: likelihood
        mh_jump_prob: 0.0
        mh_yaw_jumps:
        - 1.5707963267948966
        - 3.141592653589793
        - -1.5707963267948966
        mh_sweeps_insertion: 5
        sampler: sir
        ess_target: 0.5
        tempered_sweeps: 5
        tempered_sweeps_contact: 3
        tempered_sweeps_intermediate: 2
        vision_offset: true
        hand_eye_sigma_translation: 0.003
        hand_eye_sigma_rotation: 0.01
        height_offset: false
        height_sigma: 0.002
        contact_proposal: false
        contact_proposal_seeds: 16
        contact_proposal_share: 0.1
        contact_proposal_sigma:
        - 0.001
        - 0.001
        - 0.02
        tempered_min_step:
        - 2.0e-05
        - 2.0e-05
        - 0.0005
        independent_prob: 0.6
        tempered_max_stages: 100
        mh_delayed: true
        jump_group: near_symmetry
        near_symmetry_rtol: 0.25
        registration_proposal: false
        registration_share: 0.1
        registration_share_initial: 0.0
        registration_sigma:
        - 0.002
        - 0.002
        - 0.05
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - -0.2617993877991494
          - 0.0
          - 0.2617993877991494
          top_particles: 0
          source: local
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: true
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 12
      stop:
        rule: policy
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 1
        recovery: none
        spiral_pitch: null
      name: BC-IG (paper)
    BC-MAP:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: smc
        num_particles: 1000
        num_particles_contact: null
        alpha: 0.2
        alpha_contact: 0.02
        kernel_sigma:
        - 0.001
        - 0.001
        - 0.03
        kernel_sigma_contact:
        - 0.0005
        - 0.0005
        - 0.01
        resampling: systematic
        resample_when: always
        ess_threshold: 0.5
        weight_correction: true
        point_estimate: mode_mean
        mode_bandwidth:
        - 0.001
        - 0.001
        - 0.05
        mode_radius:
        - 0.002
        - 0.002
        - 0.2
        beta_depth: 32.0
        beta_contact: 1.0
        step_prior: smoothed
        contact_target: recursive
        depth_likelihood:
          kind: depth
        joint_likelihood:
          kind: joint
        insertion_likelihood:
          kind: insertion
        insertion_candidates: 16
        insertion_particles: 256
        mh_sweeps: 5
        mh_sweeps_contact: 0
        mh_step:
        - 0.0005
        - 0.0005
        - 0.01
        mh_target: posterior
        mh_jump_prob: 0.2
        mh_yaw_jumps:
        - 1.5707963267948966
        - 3.141592653589793
        - -1.5707963267948966
        mh_sweeps_insertion: 5
        sampler: tempered
        ess_target: 0.5
        tempered_sweeps: 5
        tempered_sweeps_contact: 3
        tempered_sweeps_intermediate: 2
        vision_offset: true
        hand_eye_sigma_translation: 0.003
        hand_eye_sigma_rotation: 0.01
        height_offset: true
        height_sigma: 0.002
        contact_proposal: false
        contact_proposal_seeds: 16
        contact_proposal_share: 0.1
        contact_proposal_sigma:
        - 0.001
        - 0.001
        - 0.02
        tempered_min_step:
        - 2.0e-05
        - 2.0e-05
        - 0.0005
        independent_prob: 0.6
        tempered_max_stages: 100
        mh_delayed: true
        jump_group: near_symmetry
        near_symmetry_rtol: 0.25
        registration_proposal: false
        registration_share: 0.1
        registration_share_initial: 0.0
        registration_sigma:
        - 0.002
        - 0.002
        - 0.05
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
      policy:
        kind: map
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: local
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        snap_to_candidates: false
      vision:
        frames: 3
      budget:
        probes: 12
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: BC-MAP
    BC-TS:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: smc
        num_particles: 1000
        num_particles_contact: null
        alpha: 0.2
        alpha_contact: 0.02
        kernel_sigma:
        - 0.001
        - 0.001
        - 0.03
        kernel_sigma_contact:
        - 0.0005
        - 0.0005
        - 0.01
        resampling: systematic
        resample_when: always
        ess_threshold: 0.5
        weight_correction: true
        point_estimate: mode_mean
        mode_bandwidth:
        - 0.001
        - 0.001
        - 0.05
        mode_radius:
        - 0.002
        - 0.002
        - 0.2
        beta_depth: 32.0
        beta_contact: 1.0
        step_prior: smoothed
        contact_target: recursive
        depth_likelihood:
          kind: depth
        joint_likelihood:
          kind: joint
        insertion_likelihood:
          kind: insertion
        insertion_candidates: 16
        insertion_particles: 256
        mh_sweeps: 5
        mh_sweeps_contact: 0
        mh_step:
        - 0.0005
        - 0.0005
        - 0.01
        mh_target: posterior
        mh_jump_prob: 0.2
        mh_yaw_jumps:
        - 1.5707963267948966
        - 3.141592653589793
        - -1.5707963267948966
        mh_sweeps_insertion: 5
        sampler: tempered
        ess_target: 0.5
        tempered_sweeps: 5
        tempered_sweeps_contact: 3
        tempered_sweeps_intermediate: 2
        vision_offset: true
        hand_eye_sigma_translation: 0.003
        hand_eye_sigma_rotation: 0.01
        height_offset: true
        height_sigma: 0.002
        contact_proposal: false
        contact_proposal_seeds: 16
        contact_proposal_share: 0.1
        contact_proposal_sigma:
        - 0.001
        - 0.001
        - 0.02
        tempered_min_step:
        - 2.0e-05
        - 2.0e-05
        - 0.0005
        independent_prob: 0.6
        tempered_max_stages: 100
        mh_delayed: true
        jump_group: near_symmetry
        near_symmetry_rtol: 0.25
        registration_proposal: false
        registration_share: 0.1
        registration_share_initial: 0.0
        registration_sigma:
        - 0.002
        - 0.002
        - 0.05
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
      policy:
        kind: thompson
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: local
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        snap_to_candidates: false
      vision:
        frames: 3
      budget:
        probes: 12
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: BC-TS
    Man-UKF:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: manifold_ukf
        vision: pose
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
        sigma_vision:
        - 0.002
        - 0.002
        - 0.03490658503988659
        sigma_sdf: 0.002
        sdf_points: 50
        sigma_contact: 0.001
        max_contact_points: 1
        process_noise:
        - 1.0e-05
        - 1.0e-05
        - 0.0001
        gate_probability: null
        alpha: 0.7
        beta: 2.0
        kappa: 0.0
      policy:
        kind: map
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: local
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        snap_to_candidates: false
      vision:
        frames: 3
      budget:
        probes: 12
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: Man-UKF
    GTSAM:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: gtsam
        solver: lm
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
        sigma_vision:
        - 0.002
        - 0.002
        - 0.03490658503988659
        huber_vision: 1.345
        sigma_contact: 0.001
        huber_contact: null
        max_contact_points: 1
        bounds_prior: true
        max_iterations: 50
        rank_tol: 1.0e-09
      policy:
        kind: map
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: local
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        snap_to_candidates: false
      vision:
        frames: 3
      budget:
        probes: 12
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: GTSAM
    BCv-SMC:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: smc
        num_particles: 1000
        num_particles_contact: null
        alpha: 0.2
        alpha_contact: 0.02
        kernel_sigma:
        - 0.001
        - 0.001
        - 0.03
        kernel_sigma_contact:
        - 0.0005
        - 0.0005
        - 0.01
        resampling: systematic
        resample_when: always
        ess_threshold: 0.5
        weight_correction: true
        point_estimate: mode_mean
        mode_bandwidth:
        - 0.001
        - 0.001
        - 0.05
        mode_radius:
        - 0.002
        - 0.002
        - 0.2
        beta_depth: 32.0
        beta_contact: 1.0
        step_prior: smoothed
        contact_target: recursive
        depth_likelihood:
          kind: depth
        joint_likelihood:
          kind: joint
        insertion_likelihood:
          kind: insertion
        insertion_candidates: 16
        insertion_particles: 256
        mh_sweeps: 5
        mh_sweeps_contact: 0
        mh_step:
        - 0.0005
        - 0.0005
        - 0.01
        mh_target: posterior
        mh_jump_prob: 0.2
        mh_yaw_jumps:
        - 1.5707963267948966
        - 3.141592653589793
        - -1.5707963267948966
        mh_sweeps_insertion: 5
        sampler: tempered
        ess_target: 0.5
        tempered_sweeps: 5
        tempered_sweeps_contact: 3
        tempered_sweeps_intermediate: 2
        vision_offset: true
        hand_eye_sigma_translation: 0.003
        hand_eye_sigma_rotation: 0.01
        height_offset: true
        height_sigma: 0.002
        contact_proposal: false
        contact_proposal_seeds: 16
        contact_proposal_share: 0.1
        contact_proposal_sigma:
        - 0.001
        - 0.001
        - 0.02
        tempered_min_step:
        - 2.0e-05
        - 2.0e-05
        - 0.0005
        independent_prob: 0.6
        tempered_max_stages: 100
        mh_delayed: true
        jump_group: near_symmetry
        near_symmetry_rtol: 0.25
        registration_proposal: false
        registration_share: 0.1
        registration_share_initial: 0.0
        registration_sigma:
        - 0.002
        - 0.002
        - 0.05
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 0
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: BCv-SMC
    BCv-PF:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: pf
        num_particles: 2000
        num_particles_contact: null
        alpha: 0.2
        alpha_contact: 0.02
        kernel_sigma:
        - 0.001
        - 0.001
        - 0.03
        kernel_sigma_contact:
        - 0.0005
        - 0.0005
        - 0.01
        resampling: systematic
        resample_when: always
        ess_threshold: 0.5
        weight_correction: true
        point_estimate: mode_mean
        mode_bandwidth:
        - 0.001
        - 0.001
        - 0.05
        mode_radius:
        - 0.002
        - 0.002
        - 0.2
        beta_depth: 32.0
        beta_contact: 1.0
        step_prior: smoothed
        contact_target: recursive
        depth_likelihood:
          kind: depth
        joint_likelihood:
          kind: joint
        insertion_likelihood:
          kind: insertion
        insertion_candidates: 16
        insertion_particles: 256
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 0
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: BCv-PF
    RANSAC+ICP:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: ransac_icp
        registration:
          method: fpfh_ransac
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: false
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
        sigma:
        - 0.002
        - 0.002
        - 0.03490658503988659
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 0
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: RANSAC+ICP
    Planar ICP:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: planar_icp
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
        sigma:
        - 0.002
        - 0.002
        - 0.03490658503988659
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 0
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: Planar ICP
    KISS-ICP:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: kiss_icp
        registration:
          method: planar_multistart
          model_points: 20000
          model_seed: 0
          max_scene_points: 1500
          min_scene_points: 30
          table_margin: 0.002
          crop_margin: 0.01
          yaw_starts: 24
          coarse_points: 300
          coarse_iterations: 12
          refine_top: 4
          iterations: 30
          max_correspondence: 0.008
          min_correspondence: 0.002
          huber: 0.001
          table_align: true
          table_window: 0.01
          table_inlier: 0.0015
          fpfh_voxel: 0.003
          ransac_iterations: 100000
        sigma:
        - 0.002
        - 0.002
        - 0.03490658503988659
        initial_guess: multistart
        coarse_iterations: 10
        voxel_size: 0.002
        max_points_per_voxel: 20
        max_iterations: 100
        convergence: 1.0e-05
        max_correspondence: 0.006
        kernel: 0.001
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 0
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: KISS-ICP
    FP:
      seed: 0
      scenario:
        geometry:
          kind: rectangle
          clearance: 0.0005
          block_footprint:
          - 0.08
          - 0.08
          block_height: 0.04
          pocket_depth: 0.025
          pocket_corners: mitre
          chamfer: 0.0
          peg_length: 0.06
          symmetry_order: null
          hole_mesh_file: null
          mesh_scale: 1.0
          size:
          - 0.03
          - 0.02
        hole_pose:
        - 0.542294
        - 0.003358
        - -0.205659
        bounds:
          center:
          - 0.55
          - 0.0
          - 0.0
          half_xy: 0.015
          half_theta: 3.141592653589793
        camera:
          width: 64
          height: 64
          fov_y: 0.6
          p_TC:
          - 0.0
          - -0.06
          - 0.08
          look_at_T:
          - 0.0
          - 0.0
          - -0.12
          observe_height: 0.12
        probe:
          reference: null
          approach_height: 0.01
          max_displacement: 0.02
          force_threshold: 5.0
          speed: 0.02
          contact_speed: 0.005
          contact_band: 0.002
          contact_band_below: 0.0005
        world:
          kind: drake_iiwa
          profile: realistic
          ideal: false
          as_built:
            parts:
              enabled: null
              width_tol: 0.0002
              min_clearance: 5.0e-05
              depth_tol: 0.0002
              height_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
              table_height_sigma: 0.0003
              table_tilt_sigma: 0.0005
            camera:
              enabled: null
              sigma_focal_rel: 0.005
              sigma_principal_rel: 0.005
              sigma_k1: 0.01
              correlated_rel: 0.7
              correlation_px: 1.5
              p_flying: 0.3
              edge_threshold: 0.004
              bias_rel: 0.004
            mount:
              enabled: null
              sigma_translation: 0.0003
              sigma_rotation: 0.0087
            kinematics:
              enabled: null
              sigma_joint_offset: 0.001
            links:
              enabled: null
              sigma_translation: 0.0002
            peg:
              enabled: null
              length_tol: 0.0003
              edge_break:
              - 0.0001
              - 0.0003
            approach:
              enabled: null
              distance: 0.01
              speed: 0.05
              final_distance: 0.002
              final_speed: 0.01
          physics:
            time_step: 0.002
            friction: 0.42
            contact_stiffness: 300000.0
            dissipation: 20.0
            hydroelastic_modulus: 50000000.0
            contact: hydroelastic
            joint_damping: 0.5
            rotor_inertia:
            - 3.0e-05
            - 3.0e-05
            - 2.0e-05
            - 2.0e-05
            - 1.0e-05
            - 6.0e-06
            - 6.0e-06
            gear_ratio: 160.0
          controller:
            K_trans: 2000.0
            K_rot: 200.0
            zeta: 0.7
            k_null: 10.0
            q_nominal:
            - 0.0
            - 0.95
            - 0.0
            - -1.6
            - 0.0
            - 0.6
            - 0.0
          insert:
            depth_fraction: 0.6
            pocket_tolerance: 0.0005
            overshoot: 0.005
            speed: 0.02
            free_speed: 0.05
            free_band: 0.003
            force_limit: 25.0
            time_limit: 2.5
            approach_height: 0.01
          hardware:
            sensor_mass: 0.255
            sensor_radius: 0.0377
            sensor_height: 0.0333
            peg_density: 7850.0
            camera_near: 0.02
            camera_far: 2.0
            table_size: 1.6
            render_peg: true
          depth_noise:
            enabled: null
            baseline: 0.018
            focal_px: 650.0
            subpixel: 0.08
            sigma_floor: 0.0001
            p_dropout: 0.005
            p_edge: 0.5
            edge_threshold: 0.004
            p_steep: 0.6
            steep_angle: 1.3
            depth_units: 0.0001
            min_range: 0.07
            max_range: 0.5
          ft_noise:
            enabled: null
            sigma_force:
            - 0.025
            - 0.025
            - 0.05
            sigma_torque:
            - 0.00125
            - 0.00125
            - 0.00125
            bias_walk_force: 0.02
            bias_walk_torque: 0.001
            initial_bias_force: 1.0
            initial_bias_torque: 0.05
            lowpass_hz: 200.0
          encoder_noise:
            enabled: null
            sigma: 2.0e-05
            offset_sigma: 5.0e-05
          hand_eye:
            enabled: null
            sigma_translation: 0.0015
            sigma_rotation: 0.005
            fixed: null
          settle_time: 0.02
          overshoot: 0.002
          descent_free_speed: 0.05
          descent_brake_distance: 0.008
          descent_brake_after: 0.003
          descent_hold: 0.3
          depth_at_probe_end: false
          wall_clock_limit: 30.0
          record: null
      estimator:
        kind: foundationpose
        repo_path: null
        iterations: 5
        model_points: 4000
        sigma:
        - 0.002
        - 0.002
        - 0.03490658503988659
      policy:
        kind: info_gain
        candidates:
          center: map
          dxy:
          - -0.004
          - -0.002
          - 0.0
          - 0.002
          - 0.004
          dtheta:
          - 0.0
          top_particles: 0
          source: modes
          mode_candidates: 3
          mode_min_mass: 0.005
          max_modes: 4
          per_mode: 2
          mode_shifts:
          - 0.0015
          - 0.003
          mode_grid_radius: 0.0045
          mode_yaw_offsets:
          - -0.1
          - 0.1
        stop:
          enabled: true
          position_spread: null
          yaw_spread: 0.03
        top_k: 64
        likelihood:
          kind: joint
        ig_depth: false
        exclude_repeats: false
        repeat_radius: 0.001
        repeat_yaw: 0.05
      vision:
        frames: 3
      budget:
        probes: 0
      stop:
        rule: mode
        mode_mass: 0.99
        position_spread: null
        yaw_spread: null
      insert:
        enabled: true
        max_attempts: 3
        recovery: belief
        spiral_pitch: null
      name: FP
  tuning_manifests:
  - ../tuning/manifest.json
