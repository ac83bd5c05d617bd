"""SCalf gait state machine: eq. 1 timing, contact-merged time state machine (§2.3.3),
trot <-> flying-trot transitions (§2.3.4). The pure core is gait_core.GaitFsm and
its collaborators (no rclpy)."""
