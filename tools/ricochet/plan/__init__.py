"""The planners and the flight tables: the robot model, the NCP free-flight planner (with its scalar fast path and
fminsearch), the shoulder profiles and the tables the firmware flies, the reduced leap model and the take-off
planner that writes what the firmware can reach."""
