"""cfplan: learning-based collision-free motion planning with circular fields (PMAF)."""

__version__ = "0.1.0"
