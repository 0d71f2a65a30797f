"""ROS 2 plumbing the fjr nodes share: parameters, subscription loop, graph, main, /tf publisher.

Imports rclpy: only the nodes (`*/node.py`) and the entry points use this package, never the pure
core (fjr_sim, fjr_controller and fjr_dlcc's pure modules; test/test_pure_imports.py).
"""
