"""Names and counts the whole package shares, defined once (imported by config and planner)."""

N_AGENTS = 7  # PMAF's virtual agents: the real one and six predictors
N_JOINTS = 7  # the Panda's arm joints
# The agents' goal heuristics, by name (planner/field.py numbers them in this order).
HEURISTIC_NAMES = ("had", "goal", "obstacle", "goal_obstacle", "velocity", "random")
GAIN_GROUPS = ("k_p", "k_v", "k_cf", "k_manip", "k_r")  # one value per agent each, then r_d
# Gain vectors a model proposes per plan when none is said (plan --depth, evaluate): tried
# in the model's order until one is safe (pick "first"), so a plan costs one rollout while
# the first is safe. On the 200 test
# scenes the shipped model's 8 (its prediction, then its portfolio bank) succeed on 95 %
# against 86 % for its prediction alone (docs/studies/learning.md, "The final check's fine
# arm model").
DEFAULT_CANDIDATES = 8
MAX_CANDIDATES = 64  # gain vectors verified per plan at most; each costs a rollout
