"""Simulated IAJR hardware: hybrid dynamics of the fixed-pivot spinner, basketball robot and tapping robot, motor and sensor models, and the sim node."""
