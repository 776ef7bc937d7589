# The paper's Listing 1 cell: the simulated human-robot cell's RGB-D camera, laser scanner and
# thermal camera fused into one 256^3 model at 2.5 cm. A mean aggregator fuses x, y, z (a count
# keeps the points per voxel); the thermal image is projected onto the voxels the geometric
# sensors built; the ThermalFilter marks the voxels at skin temperature (36.1-37.2 degC) as
# "human", among the voxels holding at least 8 points this cycle (depth noise scatters a few
# points off the surface, and the thermal image projected onto those belongs to a nearer one).
#
#   sensorclouds run configs/cell.yaml --duration 10
#   sensorclouds describe configs/cell.yaml
name: cell
grid:
  voxels: 256
  resolution: 0.025
  origin: center
options:
  threads: 2              # the cycle, and one worker on the other core (the renderers share the cycle's)
  block_capacity: 32768
  active_capacity: 262144
  rate: 30
  seed: 1
devices:
  - name: rgbd            # 640 x 480 at 30 Hz, overhead, looking down at the robot
    source: {sim: rgbd}
    inserters: [rgbd]
  - name: laser           # 541 beams over 270 deg at 25 Hz, 0.25 m above the floor
    source: {sim: laser}
    inserters: [laser_scan]
  - name: thermal         # 160 x 120 at 9 Hz, on the wall, projected onto the model's voxels
    source: {sim: thermal}
    inserters: [{module: thermal_projection, occlusion_margin: 0.10}]
aggregators:
  - {module: mean, fields: [x, y, z]}
  - {module: count, fields: [points]}
processors:
  - {module: dense_thermal_filter, lo: 36.1, hi: 37.2, min_points: 8}
