"""Pedestrian dynamics: ORCA kernels, Nash responsibility."""
