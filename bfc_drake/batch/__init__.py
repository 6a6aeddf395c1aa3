"""Batches of scenario runs on Dask distributed: `bfc-drake batch`, `reproduce`, `atlas`.

This package uses the simulation modules (`simulate`, `compare`, `scenario`,
`plots`); none of them uses it.

- `tasks`: a run as a picklable task (`ScenarioTask`) and what comes back (`TaskResult`);
- `runner`: the cluster (local or remote), the batch, progress, failures, summary;
- `reproduce`: every experiment of the paper's §V, its report and claims table (`claims`);
- `atlas`: the largest push survived per direction, controller and model error.
"""
