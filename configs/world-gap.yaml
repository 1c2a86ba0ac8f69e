# The world-gap study: each world deviation turned on ALONE on the ideal world (the world
# equals the model), plus the ideal, nominal and realistic profiles, for BC-IG, Man-UKF, GTSAM
# and ICP. A SUBSET of the tuning set (pose seed 7, seed 100; the first pose of each geometry):
# compute is scarce. Variant names are METHOD@CONDITION; docs/world-gap.md holds the table.
#   nice -n 10 bctoolkit ablate configs/world-gap.yaml --out runs/world-gap
#   bctoolkit report runs/world-gap
# Conditions (each on top of profile: ideal unless named a profile):
#   depth_noise  today's D405 range noise, dropouts, quantisation (sim/noise.py)
#   hand_eye     today's camera extrinsic error
#   ft_noise     today's F/T noise, drift, low-pass and the encoder noise
#   parts        ISO 2768-m part tolerances, rim edge break, table height and tilt
#   camera       intrinsics error, residual distortion, correlated noise, flying pixels, bias
#   mount        F/T sensor mount error
#   kinematics   arm joint zero offsets (absolute accuracy of an uncalibrated arm)
#   links        arm link-length (joint-origin) errors of the world's own plant
#   peg          peg length (ISO 2768-m) and the peg tip's edge break
#   approach     the last 10 mm of the approach to each probe start run by the controller
name: world-gap
base: episode.yaml
episode:
  estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 6}
variants:
  BC-IG@ideal:            {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal}}}
  Man-UKF@ideal:          {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal}}}
  GTSAM@ideal:            {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal}}}
  ICP@ideal:              {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal}}}
  BC-IG@nominal:          {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: nominal}}}
  Man-UKF@nominal:        {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: nominal}}}
  GTSAM@nominal:          {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: nominal}}}
  ICP@nominal:            {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: nominal}}}
  BC-IG@realistic:        {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: realistic}}}
  Man-UKF@realistic:      {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: realistic}}}
  GTSAM@realistic:        {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: realistic}}}
  ICP@realistic:          {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: realistic}}}
  BC-IG@depth_noise:      {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, depth_noise: {enabled: true}}}}
  Man-UKF@depth_noise:    {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, depth_noise: {enabled: true}}}}
  GTSAM@depth_noise:      {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, depth_noise: {enabled: true}}}}
  ICP@depth_noise:        {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, depth_noise: {enabled: true}}}}
  BC-IG@hand_eye:         {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, hand_eye: {enabled: true}}}}
  Man-UKF@hand_eye:       {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, hand_eye: {enabled: true}}}}
  GTSAM@hand_eye:         {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, hand_eye: {enabled: true}}}}
  ICP@hand_eye:           {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, hand_eye: {enabled: true}}}}
  BC-IG@ft_noise:         {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, ft_noise: {enabled: true}, encoder_noise: {enabled: true}}}}
  Man-UKF@ft_noise:       {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, ft_noise: {enabled: true}, encoder_noise: {enabled: true}}}}
  GTSAM@ft_noise:         {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, ft_noise: {enabled: true}, encoder_noise: {enabled: true}}}}
  ICP@ft_noise:           {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, ft_noise: {enabled: true}, encoder_noise: {enabled: true}}}}
  BC-IG@parts:            {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {parts: {enabled: true}}}}}
  Man-UKF@parts:          {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {parts: {enabled: true}}}}}
  GTSAM@parts:            {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {parts: {enabled: true}}}}}
  ICP@parts:              {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {parts: {enabled: true}}}}}
  BC-IG@camera:           {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {camera: {enabled: true}}}}}
  Man-UKF@camera:         {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {camera: {enabled: true}}}}}
  GTSAM@camera:           {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {camera: {enabled: true}}}}}
  ICP@camera:             {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {camera: {enabled: true}}}}}
  BC-IG@mount:            {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {mount: {enabled: true}}}}}
  Man-UKF@mount:          {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {mount: {enabled: true}}}}}
  GTSAM@mount:            {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {mount: {enabled: true}}}}}
  ICP@mount:              {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {mount: {enabled: true}}}}}
  BC-IG@kinematics:       {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {kinematics: {enabled: true}}}}}
  Man-UKF@kinematics:     {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {kinematics: {enabled: true}}}}}
  GTSAM@kinematics:       {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {kinematics: {enabled: true}}}}}
  ICP@kinematics:         {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {kinematics: {enabled: true}}}}}
  BC-IG@links:         {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {links: {enabled: true}}}}}
  Man-UKF@links:       {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {links: {enabled: true}}}}}
  GTSAM@links:         {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {links: {enabled: true}}}}}
  ICP@links:           {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {links: {enabled: true}}}}}
  BC-IG@peg:           {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {peg: {enabled: true}}}}}
  Man-UKF@peg:         {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {peg: {enabled: true}}}}}
  GTSAM@peg:           {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {peg: {enabled: true}}}}}
  ICP@peg:             {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {peg: {enabled: true}}}}}
  BC-IG@approach:      {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}, scenario: {world: {profile: ideal, as_built: {approach: {enabled: true}}}}}
  Man-UKF@approach:    {estimator: {kind: manifold_ukf}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {approach: {enabled: true}}}}}
  GTSAM@approach:      {estimator: {kind: gtsam}, policy: {kind: map}, scenario: {world: {profile: ideal, as_built: {approach: {enabled: true}}}}}
  ICP@approach:        {estimator: {kind: planar_icp}, vision_only: true, scenario: {world: {profile: ideal, as_built: {approach: {enabled: true}}}}}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 1, seed: 7}
seeds: [100]
executor: {kind: local, workers: 1}
record: false
protocol:
  tuning:
    pose_seed: 7
    count: 1
    seeds: [100]
    note: "A subset of the tuning set (configs/tuning.yaml): its report says 'not disjoint'."
