"""The PMAF planner core: plain array functions (numpy, numba), no simulator, no I/O."""
