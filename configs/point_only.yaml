# The point-only planner of issues 3-6, for comparison: the agents' costs ignore the arm and
# the controller tracks the end-effector point without whole-arm avoidance.
planner:
  arm_aware: false
rollout:
  arm_avoidance: false
