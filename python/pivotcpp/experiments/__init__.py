"""The paper's scenarios run in the simulator: scenarios (sim, exp1, walk), the driver that steps
the plant and the controller, result.json (results), tables, plots, progress and video."""
