# Contact-phase tuning: the TUNING set only (pose seed 7,
# seeds 100-102), BC-IG alone: each episode's summary carries vision_add_s_m (the BCv-SMC
# vision phase with the same streams) and the final add_s_m after probing.
#   bctoolkit ablate configs/tuning_contact.yaml --set poses.count=2 --set 'seeds=[100]' --workers 1
name: tuning_contact
base: episode.yaml
episode:
  scenario: {world: {kind: drake_iiwa, profile: realistic}}
  estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 12}   # cap; stop.rule (episode.yaml) decides
variants:
  BC-IG:   {estimator: {kind: smc, num_particles: 1000, mh_sweeps: 5}, policy: {kind: info_gain}}
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 10, seed: 7}
seeds: [100, 101, 102]
executor: {kind: local}
record: true
protocol:
  tuning:
    pose_seed: 7
    count: 10
    seeds: [100, 101, 102]
    note: "This IS the tuning sweep: its report says 'not disjoint' on purpose."
