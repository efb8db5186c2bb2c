# Depot (ros-navigation/navigation2, nav2_bringup/maps/depot.yaml at a3a97043), Apache-2.0: see LICENSE.navigation2
image: depot.pgm
mode: trinary
resolution: 0.05
origin: [0.0, 0.0, 0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.25
