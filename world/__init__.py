"""The simulated world: scenarios, pymunk physics, LiDAR, and the world process."""
