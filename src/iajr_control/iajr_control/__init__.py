"""IAJR spinner identification, feedback linearization and spring compensators (ROS-free core), thesis studies, and the control node."""
