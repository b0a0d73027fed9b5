"""The paper's teleoperation experiment in simulation: type-guided against retargeting (Table 1)."""
