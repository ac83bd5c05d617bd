"""SCalf-III stance/swing virtual model control (paper §2.3): torso virtual wrench (eq. 10),
ProxSuite force distribution (eq. 7-9, 11) and leg control (eq. 12-13). No rclpy here."""
