# The baseline: every point kept.
filters:
  - name: none
