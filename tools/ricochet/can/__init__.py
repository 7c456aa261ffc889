"""The CAN side: bus spec strings (bus), the robot's protocol over python-can, cantools and can-isotp (protocol),
and the plan container the protocol downloads (container). Imports are absolute, so `import can` in here is
still python-can."""
