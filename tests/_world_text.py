"""A minimal world file shared by the world and task tests (TOML text, one wall, 4 starts)."""

MINIMAL_WORLD = """
name = "tiny"
object_pose = [0.0, 0.0, 0.0]
[floor]
bounds = [-2.0, -2.0, 6.0, 2.0]
[[walls]]
polygon = [[2.0, -2.0], [2.2, -2.0], [2.2, -0.8], [2.0, -0.8]]
height = 0.5
[goal]
box = [4.0, -1.0, 5.5, 1.0]
[robot_starts]
given = [[-1.5, 1.5], [-1.5, -1.5], [1.5, 1.5], [1.5, -1.5]]
"""
