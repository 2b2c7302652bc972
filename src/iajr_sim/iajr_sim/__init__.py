"""Simulated IAJR hardware: hybrid dynamics of the fixed-pivot spinner, basketball robot and
tapping robot, motor and sensor models, and the sim node.

The physics core imports no ROS (docs/physics.md):

* ``params``      -- ``load_config``, ``config_from_parameters``, ``parameter_specs``, variants
* ``motor``       -- geared DC motor (thesis eq 2.1)
* ``fixed_pivot``, ``basketball``, ``tapping`` -- the robot models (``spinner`` holds the common
  interface)
* ``simulator``   -- ``Simulator``, ``BatchSimulator``
* ``sensors``, ``sensor_frame``, ``hardware`` -- encoder, IR, contact switch, ``RawSensorFrame``
  and its conversions, ``SimulatedHardware``
* ``analysis``    -- closed-form results of thesis chapter 2
* ``derivation``  -- sympy Lagrange derivation used by the tests

``sim_node`` is the only module that imports rclpy.
"""
