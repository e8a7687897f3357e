# Keep the solar structure: every panel row in view (RANSAC planes tilted 10-40 degrees from
# gravity, opaque, heights above the local ground), and the poles (plumb lines no taller than the
# panels, block by block); drop ground and vegetation.
filters:
  - name: panel_pole
    height_gate: 1.0
    panel_distance: 0.06
    block: 1.0
