"""iajr_bringup: the hardware bring-up workflow (docs/bringup.md).

ROS-free cores (tested directly): ``ir_calibration`` (thesis 5.2, eqs 5.1-5.2), ``yaml_params``
(comment-keeping edits of the robot's params file), ``identification_run`` (thesis 6.1 stop
rule, atomic saving, run comparison), ``csv_record`` (messages to CSV in ``ros2 topic echo
--csv`` order), ``run_plots`` (figures of a recording).

Commands (``ros2 run iajr_bringup <name>``; thin rclpy shells in ``ros_tools``): ``calibrate_ir``,
``bench_identify``, ``recorder``, ``plot_run``.
"""
