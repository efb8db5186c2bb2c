# Warehouse (ros-navigation/navigation2, nav2_bringup/maps/warehouse.yaml at a3a97043), Apache-2.0: see LICENSE.navigation2
image: warehouse.pgm
mode: trinary
resolution: 0.03
origin: [-15.1, -25, 0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.1
