# The TUNING set (pose seed 7, seeds 100-102) for the vision-only and Gaussian baselines
# alone, to compare with configs/tuning_contact.yaml's BC-IG episodes (same poses/seeds).
#   bctoolkit ablate configs/tuning_baselines.yaml --set poses.count=5 --set 'seeds=[100,101]' --workers 1
name: tuning_baselines
base: episode.yaml
episode:
  scenario: {world: {kind: drake_iiwa, profile: realistic}}
  estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 12}   # cap; stop.rule (episode.yaml) decides
variants:
  Man-UKF: {estimator: {kind: manifold_ukf}, policy: {kind: map}}
  BCv-SMC: {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, vision_only: true}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 10, seed: 7}
seeds: [100, 101, 102]
executor: {kind: local}
protocol:
  tuning:
    pose_seed: 7
    count: 10
    seeds: [100, 101, 102]
    note: "This IS the tuning sweep: its report says 'not disjoint' on purpose."
