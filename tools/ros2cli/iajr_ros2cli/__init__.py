"""iajr's compatible subset of ros2cli (ROS 2 Jazzy): ``ros2 run|topic|node|interface|pkg``."""

__version__ = '0.1.0'
