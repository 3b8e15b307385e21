"""The scenario corpus: many roads, speeds, manoeuvres, loads and damper policies, drawn from a seeded
distribution and simulated on dask.distributed (``rig corpus``)."""
