"""Trajectory evaluation: an estimate against a reference (a TUM or KITTI file, or a bag's GNSS
fixes), aligned, with global and per-second errors, APE/RPE through evo, errors by GNSS
availability, the report and its figures."""
