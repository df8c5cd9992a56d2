"""The DAG itself: which code each DVC stage runs (checked against dvc.yaml)."""
