# The safety monitor on a recording of your own: a folder of PCD files from one camera, their
# times in a CSV beside them, each file's VIEWPOINT (PCL's sensor origin and orientation) the
# camera's pose in the world when that frame was taken. Paths are relative to this file.
#
#   rec/cam0/frame_0000.pcd ...   x y z in the camera's frame (organized or not, NaN allowed)
#   rec/cam0/stamps.csv           file,stamp_s            <- this header line exactly
#                                 frame_0000.pcd,12.000   <- one row per file, seconds,
#                                 frame_0001.pcd,12.033      strictly increasing
#
# Record the empty cell first: the static world is built from the start of the recording.
#
#   sensorclouds scan configs/recording.yaml --out rec.scw --until 1.0
#   sensorclouds monitor configs/recording.yaml --world rec.scw --fast --events events.jsonl
#
# --fast runs every frame in timestamp order as fast as it can; each event's t is the frame's
# stamp (data time).
name: recording
grid:
  voxels: 256
  resolution: 0.025
  origin: center
options:
  rate: 30                # the scan's cycle rate: give your recording's
devices:
  - name: cam0
    source: {pcd: {files: "rec/cam0/*.pcd", stamps: rec/cam0/stamps.csv}}   # or rate: 30
    mount: viewpoint      # each frame at its file's VIEWPOINT (fixed when they all agree)
    inserters: [{module: points, points: points_cam0}]   # a count of cam0's own points
aggregators:
  - {module: mean, fields: [x, y, z]}
  - {module: count, fields: [points_cam0]}
robot:
  connection: none        # no robot connection with a recording: nothing is left out of the
                          # deviations as the robot's body (sim: the simulated cell's arm, for
                          # recordings of the simulated cell)
safety:
  tolerance: 0.05         # farther than this from the static world is a deviation
  hold: 0.5
  sensors: [cam0]         # its points in points_cam0
  regions:
    # A point cloud has no intrinsics: a region's density is the count each sensor must reach
    # (detect: needs a camera's intrinsics or a laser's geometry, or a density beside it).
    - {name: cell, kind: protective, box: {min: [-0.3, -0.8, 0.0], max: [1.3, 0.8, 2.0]},
       density: {points: 70, cluster: 0.1}}
