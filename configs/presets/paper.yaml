# The paper as written: every departure of the toolkit's defaults from the BayesContact
# paper's equations turned off (docs/paper-map.md lists each one, its key and its measured
# effect). A partial episode config, layered over the episode or sweep variant it is applied to:
#   bctoolkit run configs/episode.yaml --preset configs/presets/paper.yaml [--set ...]
#   sweep variants:  BC-IG (paper): {preset: presets/paper.yaml, policy: {kind: info_gain}}
# (later layers, the variant's own keys and --set, win over the preset).
scenario:
  world:
    depth_at_probe_end: true      # eq. 4: the contact phase observes (o^f, o^d)
estimator:
  kind: smc
  beta_depth: 1.0                 # eq. 16, 18: L_depth unscaled
  beta_contact: 1.0               # eq. 19: L_joint unscaled
  step_prior: p0                  # eq. 16, 19 as printed: log p_0 - log π_k
  weight_correction: true         # eq. 16, 19: the correction term is kept
  mh_target: likelihood           # eq. 18: acceptance on L_depth (uniform p_0)
  mh_jump_prob: 0.0               # eq. 17: the Gaussian random walk only
  mh_sweeps_contact: 0            # no MH in the contact phase
  contact_target: recursive       # one SIR step per probe (eq. 19)
  sampler: sir
  height_offset: false            # eq. 12: the part's height is known (no height nuisance)
  point_estimate: mean            # insertion at the weighted particle mean
  resampling: systematic
  resample_when: always
  joint_likelihood:
    kind: joint
    use_contact: true             # eq. 12: contact + depth + trajectory, unit weights
    use_depth: true
    use_trajectory: true
    w_contact: 1.0
    w_depth: 1.0
    w_trajectory: 1.0
    contact_mode: centroid        # eq. 8: Chamfer on the predicted contact point(s)
    sigma_c: 0.7071067811865476   # eq. 8 in SI units: 1/(2σ_c²) = 1 [1/m²], no temperature
    d_max: 1.0                    # m, no truncation inside the workspace
    p_out: 0.0                    # no probe-level outlier mixture (eq. 12 as written)
    slip_overhang: null           # no slip-in alternative (rigid contact model)
    evidence:
      sigma_rho: 1.0              # eq. 10: s_j = exp(-ρ_j), ρ_j in N·m, no |f| rescaling
policy:
  ig_depth: true                  # Alg. 1 line 6: IG predicts the end-of-probe depth image too
  candidates:
    source: local                 # Alg. 1 over A_dip around the belief (no mode-based probes)
    dtheta: [-0.2617993877991494, 0.0, 0.2617993877991494]   # A_dip ⊂ R² × SO(2) (eq. 20)
stop:
  rule: policy                    # the belief-concentration stop, no mode-aware rule
insert:
  max_attempts: 1                 # one insertion at the estimate, no recovery
  recovery: none
