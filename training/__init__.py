"""Learning and reporting on top of the planners: training scripts, evaluation, and the comparison report."""
