"""The only package that imports hebo: search space, objective, ask/tell loop, executors."""
