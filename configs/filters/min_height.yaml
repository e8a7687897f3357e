# The thesis' minimum-height filter: drop what is lower than 0.5 m above the ground. The thesis
# measured from a level plane under the sensor (`reference: sensor`, mount_height 1.0); that
# plane rises and falls with the sensor over undulating ground, and the sheet it cuts through
# the vegetation moves with it, which the scan matcher then holds still (5x the odometry error
# on the simulated serpentine). Here the ground is the lowest return of the 6 x 6 m around each
# point (2 m cells, one each side; with 1 m cells the serpentine's odometry error was 0.108 m,
# with these 0.061 m, unfiltered 0.030 m).
filters:
  - name: min_height
    height: 0.5
    reference: local
    ground_cell: 2.0
    ground_window: 1
