# The TUNING set: poses from pose seed 7 and inference seeds 100-102, disjoint from the
# table sweeps (table1*.yaml: pose seed 2026, seeds 0-4). Tune estimator/policy/likelihood
# parameters on this sweep only, never on the table's poses or seeds.
#   bctoolkit ablate configs/tuning.yaml --set 'variants.BC-IG.estimator.beta_contact=0.5'
name: tuning
base: episode.yaml
episode:
  scenario: {world: {kind: drake_iiwa, profile: realistic}}
  estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 12}   # cap; stop.rule (episode.yaml) decides
variants:
  BC-IG:   {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}}
  BCv-SMC: {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, vision_only: true}
  Man-UKF: {estimator: {kind: manifold_ukf}, policy: {kind: map}}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 10, seed: 7}
seeds: [100, 101, 102]
executor: {kind: local}
protocol:
  tuning:
    pose_seed: 7
    count: 10
    seeds: [100, 101, 102]
    note: "This IS the tuning sweep: give its directory to the tables' reports (--holdout)."
