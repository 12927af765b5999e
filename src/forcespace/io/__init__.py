"""Reading and writing: HDF5 results, LF_DEM output, GSD trajectories."""
