"""People-as-planner following, local planner, robot interface (planned)."""
