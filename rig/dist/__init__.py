"""Work spread over dask.distributed: the one way the rig opens a cluster (tuning, the scenario corpus)."""
