# Play a ROS 2 bag (MCAP or sqlite3) back through an estimator: your robot's recording, or the
# template that `bctoolkit export-bag` writes from the simulated world. Topics, frames and the
# probe marker: configs/README.md ("ROS 2 bags"). Playback is open-loop: `bctoolkit run`
# replays the bag's probes in order (policy.kind=recorded) and caps budget.probes at their number.
#   bctoolkit export-bag configs/episode.yaml --out episode_bag
#   bctoolkit run configs/rosbag.yaml --set scenario.world.path=episode_bag [--meshcat]
name: rosbag
seed: 0
scenario:
  geometry: {kind: rectangle_teeth}
  hole_pose: null      # the measured true pose [x, y, θ] (m, m, rad) when the bag has no
                       # /bctoolkit/ground_truth: the episode scores the estimates against it
  bounds: {center: [0.55, 0.0, 0.0], half_xy: 0.015, half_theta: 3.141592653589793}
  world:
    kind: rosbag
    path: episode_bag
    topics:
      depth: /camera/depth/image_raw            # sensor_msgs/Image, 16UC1 (mm) or 32FC1 (m)
      camera_info: /camera/depth/camera_info    # sensor_msgs/CameraInfo
      wrench: /ft_sensor/wrench                 # geometry_msgs/WrenchStamped in frames.sensor
      tf: /tf                                   # tf2_msgs/TFMessage: world -> ... -> peg_tip
      tf_static: /tf_static                     # peg_tip -> ft_sensor, peg_tip -> camera
      probe: /bctoolkit/probe                   # std_msgs/String, one JSON marker per probe
    frames: {world: world, tool: peg_tip, sensor: ft_sensor, camera: camera_depth_optical_frame}
estimator:
  kind: smc
  num_particles: 2000
vision:
  frames: 3            # depth images stamped before the first probe
budget:
  probes: 8            # capped at the bag's probes
insert: false          # a recording cannot insert at a new estimate
