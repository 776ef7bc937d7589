# The safety monitor on the simulated cell: the RGB-D camera and the laser scanner evaluated
# each on its own and fused, the arm's UR5 chain (the cell's controller) left out of the ROI, two
# regions around the arm: a warning zone (SLOW) and a protective zone (STOP) grown by ISO/TS
# 15066 speed and separation monitoring at the arm's current speed. The thermal camera still
# marks skin, as in cell.yaml; it is not a safety sensor here.
#
#   sensorclouds scan configs/monitor.yaml --out cell.scw
#   sensorclouds monitor configs/monitor.yaml --world cell.scw --duration 30 --events events.jsonl
name: monitor
grid:
  voxels: 256
  resolution: 0.025
  origin: center
options:
  threads: 2
  block_capacity: 32768
  active_capacity: 262144
  rate: 30
  seed: 1
devices:
  - name: rgbd
    source: {sim: rgbd}
    inserters: [{module: depth_image, points: points_rgbd}]   # geometry only: colour is not evaluated
  - name: laser
    source: {sim: laser}
    inserters: [{module: laser_scan, points: points_laser}]
  - name: thermal
    source: {sim: thermal}
    inserters: [{module: thermal_projection, occlusion_margin: 0.10}]
aggregators:
  - {module: mean, fields: [x, y, z]}
  - {module: count, fields: [points_rgbd, points_laser]}
processors:
  - {module: dense_range_filter, field: temperature, points: points_rgbd, lo: 36.1, hi: 37.2,
     min_points: 8, mask: human}
robot:
  connection: sim         # the cell's controller: joint states at 125 Hz, commands obeyed
  link_radius: 0.09       # capsules between link origins (covers the joint housings)
  tool_length: 0.12
  margin: 0.05
safety:
  tolerance: 0.06         # farther than this from the static world is a deviation
  hold: 0.5               # clear for this long before the arm may speed up again
  slow_fraction: 0.3
  sensors: [rgbd, laser]  # points counted per sensor in points_rgbd, points_laser
  regions:
    - name: arm_zone
      kind: protective
      cylinder: {centre: [0, 0], radius: 0.55, z: [0.0, 2.2]}
      ssm: {human_speed: 1.6, reaction: 0.1, stop_time: 0.3}
      density: {points: 70, cluster: 0.1}   # the fused model: 70 points in 1 dm^3
      detect: 0.07                          # each sensor: a 70 mm leg at the zone's far side
    - name: approach
      kind: warning
      cylinder: {centre: [0, 0], radius: 2.2, z: [0.0, 2.2]}
      density: {points: 70, cluster: 0.1}
      detect: 0.07
      k: 2
      n: 3
