"""SCalf planner: z key points (eq. 3-5), cubic segments (eq. 6), Raibert placement (eq. 2),
torso targets and terrain adaptation (§2.3.5). The pure core is planner_core (no rclpy)."""
