"""SCalf-III robot description: parameters (robot.yaml) and leg kinematics, no rclpy."""
