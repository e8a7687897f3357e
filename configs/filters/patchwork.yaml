# Patchwork++ ground removal, for comparison (needs: pip install 'solarslam[patchwork]').
filters:
  - name: patchwork
    sensor_height: 1.0
