"""The DAG: stage registry (single source of truth), dvc.yaml generation, stage runtime helpers."""
