"""SCalf torso state estimator: pure-Python core (estimator_core) and its ROS 2 node."""
