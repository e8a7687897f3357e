# The thesis' minimum-height filter: drop what is lower than 0.5 m above the ground under the sensor.
filters:
  - name: min_height
    height: 0.5
    mount_height: 1.0
