# A scripted world run (no estimator): depth frames, a sweep of guarded probes across the hole
# block, then an insertion at the true pose. Writes the HDF5 recording (schema:
# bctoolkit/sim/replay.py) that the `replay` adapter plays back.
#   bctoolkit run configs/scripted_probes.yaml          (or bctoolkit.sim.scripted.run_scripted)
seed: 0
name: scripted_probes
scenario:
  geometry: {kind: rectangle_teeth}
  hole_pose: [0.553, -0.004, 0.4]     # true pose (x [m], y [m], θ [rad]); null: drawn in bounds
  bounds: {center: [0.55, 0.0, 0.0], half_xy: 0.015, half_theta: 3.141592653589793}
  probe: {approach_height: 0.01, max_displacement: 0.02, force_threshold: 5.0, speed: 0.02}
  world:
    kind: drake_iiwa
    depth_at_probe_end: false
script:
  depth_frames: 2
  probes:                               # [dx, dy, dθ] relative to the probe reference
    - [-0.090, 0.0, 0.0]                # off the block: max displacement
    - [-0.030, 0.0, 0.0]                # top face
    - [-0.010, 0.0, 0.0]                # over the pocket rim
    - [0.003, -0.004, 0.4]              # aligned with the pocket: descends into it
    - [0.003, -0.004, 0.0]              # pocket, yaw off: hits the rim
    - [0.030, 0.0, 0.0]                 # top face
    - [0.0, 0.030, 0.0]                 # top face
    - [0.0, 0.090, 0.0]                 # off the block
  insert: ground_truth
  recording: recording.h5
