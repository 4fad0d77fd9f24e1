"""The robots' geometry, defined once: every package reads it from here.

The paper's robots (TurtleBot3 Burger footprints in its experiments) are discs; the
filter controls a look-ahead point ahead of the centre, and a robot has reached its
goal when that point is close enough. The world simulates these bodies
(:mod:`world.sim`), the built-in filters use the same numbers (:mod:`agents.params`;
a scenario that sets others for them is refused), and reports judge arrival by them.
"""

#: Radius of every robot's body (m).
ROBOT_RADIUS = 0.1
#: Distance (m) of the controlled look-ahead point ahead of the centre (docs/algorithm.md 1).
LOOKAHEAD = 0.06
#: A look-ahead point this close to its goal (m) has reached it.
GOAL_TOLERANCE = 0.05
