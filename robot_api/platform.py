"""The platform's dimensions that the robot side may know, as a robot description would give them
(a TurtleBot 2 base with a side arm). The simulator builds its robot to the same numbers."""

#: Inscribed radius of the base's footprint (m).
ROBOT_RADIUS = 0.18
