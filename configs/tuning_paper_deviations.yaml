# The measured effect of each deviation from the paper (docs/paper-map.md): the tuned BC-IG
# against the same BC-IG with ONE deviation turned off (set to the paper's literal value), and
# against the whole paper preset, on a SUBSET of the tuning set: 5 geometries x the first 4
# tuning poses (pose seed 7) x seed 100 = 20 scenarios, with budgets below tuning.yaml's
# (N = 600, gamma = 3 frames, 5 MH sweeps, 4 probes; tuning.yaml: N = 1000, 6 probes) so the
# 260 episodes run in ~45 min on one shared core. Paired differences:
#   bctoolkit ablate configs/tuning_paper_deviations.yaml --out runs/paper_deviations
#   python bench/paper_deviations.py runs/paper_deviations/results.jsonl
name: tuning_paper_deviations
base: episode.yaml
episode:
  estimator: {kind: smc, num_particles: 600, mh_sweeps: 5}
  vision: {frames: 3}
  budget: {probes: 4}
variants:
  BC-IG: {policy: {kind: info_gain}}
  BC-IG (paper): {preset: presets/paper.yaml, policy: {kind: info_gain}}
  off:step_prior: {estimator: {step_prior: p0}, policy: {kind: info_gain}}
  off:beta_depth: {estimator: {beta_depth: 1.0}, policy: {kind: info_gain}}
  off:contact_score: {estimator: {joint_likelihood: {kind: joint, contact_mode: centroid, sigma_c: 0.7071067811865476, d_max: 1.0}}, policy: {kind: info_gain}}
  off:point_estimate: {estimator: {point_estimate: mean}, policy: {kind: info_gain}}
  off:depth_at_probe_end: {scenario: {world: {depth_at_probe_end: true}}, policy: {kind: info_gain}}
  off:mh_jump: {estimator: {mh_jump_prob: 0.0}, policy: {kind: info_gain}}
  off:mh_target: {estimator: {mh_target: likelihood}, policy: {kind: info_gain}}
  off:p_out: {estimator: {joint_likelihood: {kind: joint, p_out: 0.0}}, policy: {kind: info_gain}}
  off:slip_in: {estimator: {joint_likelihood: {kind: joint, slip_overhang: null}}, policy: {kind: info_gain}}
  off:force_rescale: {estimator: {joint_likelihood: {kind: joint, evidence: {sigma_rho: 1.0}}}, policy: {kind: info_gain}}
  # off:ig_yaw_candidates (IG 3-4x slower; chose the same actions as BC-IG on the first 5
  # scenarios): bctoolkit ablate ... --set 'variants.off:ig_yaw_candidates={policy: {kind: info_gain, candidates: {dtheta: [-0.2618, 0.0, 0.2618]}}}'
geometries: [rectangle, ellipse, rectangle_teeth, ellipse_teeth, arch]
poses: {count: 4, seed: 7}
seeds: [100]
executor: {kind: local, workers: 1}
protocol:
  tuning:
    pose_seed: 7
    count: 4
    seeds: [100]
    note: "A subset of the tuning set (configs/tuning.yaml): its report says 'not disjoint' on purpose."
report:
  ours: BC-IG
  vision_baseline: BC-IG (paper)
  parametric: off:step_prior
  others: []
  map_variant: off:beta_depth
