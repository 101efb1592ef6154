"""What each node does, as pure objects the nodes call (no rclpy).

A node converts messages and time into calls on its stage and publishes what
the stage returns; the stage holds the state and answers "what is my status
now" as a pure function of that state (the model of ros/diagnostics' task
classes). The offline chain (:mod:`bearing_monitor.stages.chain`) runs the
same stages over a bag, so ``bearing-monitor analyze BAG`` answers what the
nodes answer on its replay.
"""
