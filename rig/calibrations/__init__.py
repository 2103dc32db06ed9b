"""Calibration procedures: each a run on the rig that ends in a new calibration record."""
