"""Scenes: workcell families (families), the random draw of obstacles, starts and goals
(sampling), and the generation of whole scenes in the simulator (generate)."""
