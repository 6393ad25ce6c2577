"""Datasets: the demonstration format (zarr), collecting demonstrations with the scripted expert,
GG-CNN's label renders, and the export to LeRobot's dataset layout."""
