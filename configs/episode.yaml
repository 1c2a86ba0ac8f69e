# The default single episode: BC-IG (BayesContact SMC + information-gain probing) on
# Rectangle-teeth in the Drake iiwa14 world.
#   bctoolkit run configs/episode.yaml [--set KEY=VALUE ...] [--out DIR]
# Budgets: --set budget.probes=N --set vision.frames=G --set estimator.num_particles=N
#          --set seed=S --set 'scenario.hole_pose=[x, y, theta]'  (m, m, rad; null: sampled)
# Swap the method: --set estimator.kind=manifold_ukf --set policy.kind=map
# The old probing (grid around the MAP state, concentration stop, 8 probes):
#   --set policy.candidates.source=local --set stop.rule=policy --set budget.probes=8
# The SMC's sampler: tempered (default; --set estimator.sampler=sir for the paper's SIR + MH),
#   with the hand-eye offset nuisance (docs/decisions.md, 'Exact SMC: default sampler')
name: episode
seed: 0
scenario:
  geometry: {kind: rectangle_teeth}
  hole_pose: [0.553, -0.004, 0.7]
  bounds: {center: [0.55, 0.0, 0.0], half_xy: 0.015, half_theta: 3.141592653589793}
  # the world: ideal | nominal | realistic (docs/world-gap.md); realistic draws as-built parts,
  # camera, F/T mount and arm calibration errors per scenario
  world: {kind: drake_iiwa, profile: realistic}
estimator:
  kind: smc
  num_particles: 2000
  height_offset: true           # the part's apparent height in the robot's frame as a nuisance
policy:
  kind: info_gain
  candidates: {source: modes}   # the local grid plus mode-discriminating probes; local: the grid
vision:
  frames: 3
budget:
  probes: 12                    # the hard cap; the stop rule decides before it
stop:
  rule: mode                    # heaviest yaw mode >= mode_mass and tighter than the clearance
  mode_mass: 0.99
insert: {enabled: true, max_attempts: 3, recovery: belief}
