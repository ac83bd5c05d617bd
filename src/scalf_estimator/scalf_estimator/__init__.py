"""SCalf torso state estimator: pure-Python core (the estimator_core facade and its parts) and
its ROS 2 node."""
