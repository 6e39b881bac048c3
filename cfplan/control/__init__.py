"""The closed loop: the reactive planner a robot program calls each frame (reactive)."""
