"""Scoring models on a task's test split: ``predictions`` the documented file a model
writes (so that outside models are scored too), ``score`` the benchmark figures of such a
file and the ground truth's own. Callers import the modules."""
