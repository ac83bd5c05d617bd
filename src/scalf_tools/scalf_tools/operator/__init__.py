"""Operator tools: the scenario runner (`scenario_run`: starts the graph, applies a scenario's
events, judges the run; with `processes`, `ros_operator`, `scenario_report`), the keyboard
teleop (`teleop_core`, `teleop_keyboard_node`) and the demo operator (`demo_operator`).
"""
