"""Evaluation: the methods compared, the judge on the true scene, the report (stages/evaluate
runs them over a scenes file)."""
